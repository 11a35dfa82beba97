"""What a runner drives: a sans-I/O core that takes frames and ticks and returns frames."""

from __future__ import annotations

from typing import Protocol

import can


class Core(Protocol):
    def on_frame(self, frame: can.Message, t: float) -> list[can.Message]: ...

    def on_tick(self, t: float) -> list[can.Message]: ...
