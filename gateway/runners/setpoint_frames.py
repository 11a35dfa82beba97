"""Run the motion software's side of input.source = can (SetpointSender) on the configured bus in
real time: `lashgate send-motion` with SETPOINT frames."""

from __future__ import annotations

import threading
from typing import Callable

from gateway.config import MachineConfig
from gateway.motion.setpoint_sender import SetpointSender
from gateway.runners.bus import open_bus
from gateway.runners.realtime import RealTimeRunner


def send_setpoint_frames(cfg: MachineConfig, positions: Callable[[float], list[float]], key: bytes | None,
                         rate: float, duration: float | None, stop: threading.Event) -> SetpointSender:
    """Every axis' SETPOINT frame `rate` times a second until `duration` s (None: until `stop`);
    returns the sender, for its counts. Raises BusOpenError when the bus does not open."""
    core = SetpointSender(cfg, positions, key)
    bus = open_bus(cfg.bus)
    try:
        RealTimeRunner(core, bus, 1.0 / rate).run(duration, stop)
    finally:
        bus.shutdown()
    return core
