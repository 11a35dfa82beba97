"""An identification as a job: the routine's core through the one lifecycle (gateway.runners.lifecycle).

On the virtual bus it runs against the built-in emulator in simulated time, as fast as it goes;
on any other bus in real time against the drives. Either way it ends through the gateway's
stop (Enable=0, zero torque on the wire) and a stop before the routine's end is an abort.
"""

from __future__ import annotations

import threading
from typing import Callable

from gateway.identify.routine import Identification
from gateway.runners.lifecycle import Result, run_lifecycle


def run_identification(idn: Identification, duration: float, stop: threading.Event | None = None,
                       progress: Callable[[float], None] | None = None) -> Result:
    cfg = idn.cfg
    emulated = cfg.bus.interface == "virtual"
    try:
        return run_lifecycle(cfg, idn, with_emulator=emulated, simulated=emulated, duration=duration, stop=stop,
                             on_tick=progress, done=lambda: idn.done,
                             stop_core=lambda t, reason: idn.gateway.stop())
    finally:
        if not idn.done:
            idn.aborted = idn.aborted or "stopped before the end"
