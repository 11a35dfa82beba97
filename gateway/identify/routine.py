"""The guarded identification routine on one axis: the gateway core under a reduced torque limit
runs the excitation with the plain PID (no compensator: the raw play is what is measured),
records every cycle and stops at the end, at the first fault, or at a guard. Sans-I/O: it is
a core (on_frame, on_tick) for the lock-step runner (emulated) or the real-time runner (live).

Guards: the torque limit is `max_torque` (default a quarter of the axis' limit) and the slew
limit the axis' own; the strokes must fit inside the soft limits about where the axis stands;
every watchdog of the axis stays armed; any fault aborts with zero torque; at the end the
axis is disabled (zero torque, Enable=0).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from gateway.axis import AxisState
from gateway.bench.variants import only_axis
from gateway.config import MachineConfig
from gateway.control.registry import is_speed_loop
from gateway.core import GatewayCore
from gateway.identify.estimate import estimate
from gateway.identify.excitation import Excitation, ExcitationSettings


class IdentifyRefused(ValueError):
    """The routine cannot run on this axis as configured (the reason says why)."""


@dataclass(frozen=True)
class IdentifySettings:
    excitation: ExcitationSettings = ExcitationSettings()
    max_torque: float | None = None  # N·m; None: a quarter of the axis' limit
    threshold: float = 2.0  # N·m of shaft torque: beyond it the gear is on a flank


def prepared(cfg: MachineConfig, axis: str, settings: IdentifySettings) -> MachineConfig:
    """The machine reduced to the axis, under the plain PID and the routine's torque limit."""
    if axis not in cfg.axes:
        raise IdentifyRefused(f"no axis {axis!r} (axes: {', '.join(cfg.axes)})")
    a = cfg.axes[axis]
    pid = cfg.controllers.get("pid", a.controller)
    if is_speed_loop(pid.type):
        raise IdentifyRefused(f"axis {axis!r} runs a speed loop: identify needs a position loop "
                              "(a [controllers.pid] table)")
    limit = settings.max_torque if settings.max_torque is not None else 0.25 * a.limits.max_torque
    if not 0.0 < limit <= a.limits.max_torque:
        raise IdentifyRefused(f"--max-torque must be in (0, {a.limits.max_torque:g}] N·m (the axis' limit)")
    ex = settings.excitation
    span = min(a.motion.soft_max - a.motion.park_position, a.motion.park_position - a.motion.soft_min)
    if max(ex.amplitude, ex.sine_amplitude) > span:
        raise IdentifyRefused(f"amplitude {ex.amplitude:g} rad exceeds the soft limits' room ({span:g} rad)")
    a = dataclasses.replace(a, controller=pid, limits=dataclasses.replace(a.limits, max_torque=limit))
    return dataclasses.replace(only_axis(cfg, axis), axes={axis: a})


class _Reference:
    def __init__(self, excitation: Excitation):
        self.excitation = excitation

    def reference(self, axis: str, t: float):
        return self.excitation.reference(t)


class Identification:
    def __init__(self, cfg: MachineConfig, axis: str, settings: IdentifySettings = IdentifySettings()):
        self.cfg = prepared(cfg, axis, settings)
        self.name, self.settings = axis, settings
        self.excitation = Excitation(settings.excitation)
        self.gateway = GatewayCore(self.cfg, _Reference(self.excitation))
        self.axis = self.gateway.axes[axis]
        self.rows: list[tuple] = []
        self.done = False
        self.aborted: str | None = None
        self._enabled_at: float | None = None
        self.gateway.enable(0.0)

    # core interface
    def on_frame(self, frame, t):
        return self.gateway.on_frame(frame, t)

    def failsafe(self, t):
        return self.gateway.failsafe(t)

    def after_tick(self):
        self.gateway.after_tick()

    def on_tick(self, t):
        a = self.axis
        if not self.done:
            if a.state == AxisState.FAULT:
                self.aborted, self.done = f"axis fault: {a.fault_reason}", True
            elif a.state == AxisState.ENABLED and self.excitation.centre is None:
                self._start(t)
            elif self.excitation.centre is not None:
                phase = self.excitation.phase(t)
                if phase == "done":
                    self.done = True
                    self.gateway.stop()
                else:
                    self.rows.append((t, a.motor_position, a.motor_velocity,
                                      a.load_position if a.has_load_encoder else np.nan, a.torque, phase))
        return self.gateway.on_tick(t)

    def _start(self, t: float) -> None:
        a, m = self.axis, self.axis.cfg.motion
        ex = self.settings.excitation
        room = min(m.soft_max - a.motor_position, a.motor_position - m.soft_min)
        if max(ex.amplitude, ex.sine_amplitude) > room:
            self.aborted, self.done = (f"the axis stands at {a.motor_position:+.4f} rad: ±{ex.amplitude:g} rad "
                                       f"would leave the soft limits [{m.soft_min:g}, {m.soft_max:g}]"), True
            self.gateway.stop()
            return
        self.excitation.start(a.motor_position, t)

    def recording(self) -> dict:
        if not self.rows:
            return {}
        cols = list(zip(*self.rows))
        rec = {k: np.asarray(v, dtype=float) for k, v in zip(("t", "motor", "speed", "load", "torque"), cols[:5])}
        rec["phase"] = np.asarray(cols[5])
        if not self.axis.has_load_encoder:
            rec["load"] = None
        return rec

    def result(self) -> dict:
        return estimate(self.recording(), self.axis.cfg, self.settings.threshold, self.settings.excitation.speed)
