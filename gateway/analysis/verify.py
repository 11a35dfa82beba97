"""Check a describing-function prediction against the emulator: the same loop in lock-step.

The axis runs alone with its configured cue and load for `duration`; the cycle is measured on
the twist θd over the final `window`: amplitude (max − min)/2 about its mean, frequency from
its mean crossings. A twist that moves less than a tenth of the half gap is "no cycle".
"""

from __future__ import annotations

import math

from gateway.bench.metrics import oscillation
from gateway.bench.simulate import simulate
from gateway.bench.variants import only_axis, with_controller
from gateway.config import ControllerConfig, MachineConfig


def simulated_cycle(cfg: MachineConfig, axis: str, controller: ControllerConfig, duration: float = 6.0,
                    window: float = 1.0) -> dict:
    machine = with_controller(only_axis(cfg, axis), controller)
    tr = simulate(machine, duration)[axis]
    t, twist = tr["t"], tr["twist"]
    sel = t >= t[-1] - window
    p2p, hz = oscillation(twist[sel], t[sel])
    alpha = tr.alpha
    cycle = p2p / 2.0 >= 0.1 * alpha and hz > 0.0
    return {"cycle": bool(cycle), "amplitude": p2p / 2.0, "hz": hz if cycle else 0.0,
            "omega": 2.0 * math.pi * hz if cycle else 0.0, "duration": duration, "window": window}
