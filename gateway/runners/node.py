"""What a runner drives: a sans-I/O core that takes frames and ticks and returns frames."""

from __future__ import annotations

from typing import Protocol

import can


class Core(Protocol):
    def on_frame(self, frame: can.Message, t: float) -> list[can.Message]: ...

    def on_tick(self, t: float) -> list[can.Message]: ...

    # optional: `after_tick()`, called once the tick's frames are sent (GatewayCore.after_tick)


def blame(exc: BaseException, core: object) -> None:
    """Note on `exc` which core raised it (the first to be named keeps it): a runner that steps
    several cores (the gateway and the built-in emulator) reports the right one."""
    if not hasattr(exc, "lashgate_core"):
        exc.lashgate_core = type(core).__name__  # type: ignore[attr-defined]


def blamed(exc: BaseException, default: object) -> str:
    """The name of the core that raised `exc`, else of `default`."""
    return getattr(exc, "lashgate_core", None) or type(default).__name__
