"""The machine supervisor: parked, armed, e-stop and fault for the whole cabin. Sans-I/O.

It is the gateway's reference source. Every reference comes out of a per-axis ramp limited in
velocity and acceleration, so no state change is a jump:

- PARKING: every axis goes to its park position at its park speed; then PARKED.
- PARKED: holding the park position, enabled. `arm` (only here, and only with a fresh input
  stream) starts RUNNING.
- RUNNING: following the motion software's targets (soft-limited, rebuilt between samples by
  the input's interpolation, rate-limited). `park`, or
  the input stream going silent for input.timeout, parks the machine.
- ESTOP: `estop` from any state: every axis Enable=0, zero torque, at once. Latched.
- FAULT: any axis fault (feedback silence, drive fault, following error, ...): that axis is at
  zero torque (the axis' own fault), every other axis stops within its acceleration limit and
  holds where it stopped. Latched.
- `reset` (from ESTOP or FAULT) clears the faults, re-enables and parks.
- STOPPING: `stop` from any state, the end of every run (after parking, where it could): every
  axis Enable=0, zero torque, and nothing enables again; no command leaves it.
"""

from __future__ import annotations

from enum import Enum
from typing import Callable

from gateway.axis import AxisState
from gateway.control import Reference
from gateway.control.ramp import RampFollower
from gateway.core import GatewayCore
from gateway.motion.setpoint_input import SetpointInput
from gateway.motion.setpoint_mac import draw_session
from gateway.motion.smoothing import ReferenceSmoother


FOLLOW_BANDWIDTH = 30.0  # rad/s: the ramp's linear zone while it follows the stream (see RampFollower)


class MachineState(str, Enum):
    STARTING = "starting"
    PARKING = "parking"
    PARKED = "parked"
    RUNNING = "running"
    ESTOP = "estop"
    FAULT = "fault"
    STOPPING = "stopping"


class CommandRefused(RuntimeError):
    pass


class Supervisor:
    def __init__(self, gateway_cfg, setpoints: SetpointInput):
        self.cfg = gateway_cfg
        self.input = setpoints
        self.motion = {n: a.motion for n, a in gateway_cfg.axes.items()}
        self.ramps = {n: RampFollower() for n in gateway_cfg.axes}
        self.smoothers = {n: ReferenceSmoother(a.motion.reference_bandwidth) for n, a in gateway_cfg.axes.items()}
        self.state = MachineState.STARTING
        self.reason = "starting: waiting for every axis' feedback"
        self.stopped_from: tuple[MachineState, str] | None = None  # (state, reason) the stop found
        self.gateway: GatewayCore | None = None
        self._last_t: float | None = None
        self.events: list[tuple[float, str]] = []  # (time, what happened), for the status and the log

    def bind(self, gateway: GatewayCore) -> None:
        self.gateway = gateway

    # ------------------------------------------------------------ ReferenceSource
    def reference(self, axis: str, t: float) -> Reference:
        r = self.smoothers[axis]
        return Reference(r.position, r.velocity, r.acceleration)

    # ------------------------------------------------------------------ commands
    def arm(self, t: float) -> None:
        if self.state != MachineState.PARKED:
            raise CommandRefused(f"arm needs the machine parked; it is {self.state.value}")
        if self.input.exposure is not None:
            raise CommandRefused(self.input.exposure)
        if not self.input.fresh(t):
            refused = f" (last refused: {self.input.last_refused})" if self.input.last_refused else ""
            raise CommandRefused("arm needs a live motion input stream; no valid datagram within "
                                 f"{self.input.cfg.timeout:g} s" + refused)
        self._to(MachineState.RUNNING, "armed", t)

    def park(self, t: float) -> None:
        if self.state == MachineState.STOPPING:
            raise CommandRefused("the gateway is stopping")
        if self.state in (MachineState.ESTOP, MachineState.FAULT):
            raise CommandRefused(f"the machine is in {self.state.value}: reset it first")
        if self.state == MachineState.RUNNING:
            self._to(MachineState.PARKING, "park requested", t)

    def estop(self, t: float) -> None:
        self.gateway.estop()
        self._to(MachineState.ESTOP, "e-stop", t)

    def stop(self, t: float, reason: str = "stopping") -> None:
        """The end of the run: every axis disabled for good (the only way the service disables)."""
        self.gateway.stop()
        if self.state != MachineState.STOPPING:
            self.stopped_from = (self.state, self.reason)
            self._to(MachineState.STOPPING, reason, t)

    def reset(self, t: float) -> None:
        if self.state not in (MachineState.ESTOP, MachineState.FAULT):
            raise CommandRefused(f"nothing to reset: the machine is {self.state.value}")
        self.gateway.reset()
        self._to(MachineState.STARTING, "reset", t)

    # ----------------------------------------------------------------------- tick
    def on_tick(self, t: float) -> None:
        """Call once per cycle, before the gateway's own tick."""
        gw = self.gateway
        # a late tick (a stalled host) does not let the references leap: they advance two cycles at most
        dt = 0.0 if self._last_t is None else min(t - self._last_t, 2.0 / self.cfg.cycle_hz)
        self._last_t = t
        if self.state == MachineState.STOPPING:
            return
        axes = gw.axes
        faulted = [n for n, a in axes.items() if a.state == AxisState.FAULT]
        if faulted and self.state not in (MachineState.FAULT, MachineState.ESTOP, MachineState.STARTING):
            a = axes[faulted[0]]
            self._to(MachineState.FAULT, f"axis {faulted[0]} fault: {a.fault_reason}", t)
        if self.state == MachineState.STARTING:
            if all(a.last_feedback_t is not None for a in axes.values()) and not faulted:
                for n, a in axes.items():  # start the ramps where the cabin is
                    here = a.load_position if a.load_position is not None else a.motor_position
                    self.ramps[n].reset(here)
                    self.smoothers[n].reset(here)
                gw.enable(t)
                self._to(MachineState.PARKING, "parking from where the cabin stands", t)
            return
        if self.state == MachineState.RUNNING and self.input.interruption:
            self._to(MachineState.PARKING, self.input.interruption, t)
        elif self.state == MachineState.RUNNING and not self.input.fresh(t):
            self._to(MachineState.PARKING, f"motion input silent for more than {self.input.cfg.timeout:g} s", t)
        self.input.interruption = None
        self.input.locked = self.state == MachineState.RUNNING
        for n, ramp in self.ramps.items():
            m = self.motion[n]
            # following the stream: a linear zone that follows a smooth target without chattering;
            # parking and stopping: none, so the ramp lands on its target exactly
            ramp.bandwidth = FOLLOW_BANDWIDTH if self.state == MachineState.RUNNING else 0.0
            if self.state == MachineState.RUNNING:
                target, velocity, acceleration = self.input.target(n, t)
                # within the soft limits, also while it catches up with a stream that turns near one
                ramp.step(target, m.max_velocity, m.max_acceleration, dt, velocity, acceleration,
                          bounds=(m.soft_min, m.soft_max))
            elif self.state in (MachineState.PARKING, MachineState.PARKED):
                ramp.step(m.park_position, m.park_speed, m.max_acceleration, dt)
            elif self.state == MachineState.FAULT:  # quick stop: brake to standstill and hold
                stop_at = ramp.position + ramp.velocity * abs(ramp.velocity) / (2.0 * m.max_acceleration)
                ramp.step(stop_at if not ramp.at_rest else ramp.position, m.max_velocity, m.max_acceleration, dt)
        for n, ramp in self.ramps.items():
            self.smoothers[n].step(ramp.position, ramp.velocity, ramp.acceleration, dt)
        if self.state == MachineState.PARKING and all(
                r.at_rest and r.position == self.motion[n].park_position and self.smoothers[n].at_rest
                for n, r in self.ramps.items()):
            self._to(MachineState.PARKED, "parked", t)

    def _to(self, state: MachineState, reason: str, t: float) -> None:
        self.state, self.reason = state, reason
        self.events.append((t, f"{state.value}: {reason}"))
        del self.events[:-50]

    # ---------------------------------------------------------------------- status
    def status(self, t: float) -> dict:
        gw = self.gateway
        axes = {}
        for n, a in gw.axes.items():
            est = getattr(a.controller, "estimate", None)
            axes[n] = {"state": a.state.value, "fault": a.fault_reason, "reference": a.reference.position,
                       "motor_position": a.motor_position, "load_position": a.load_position,
                       "torque": a.torque, "error": a.error,
                       "backlash_estimate": est.play if est is not None else None,
                       "compensation": getattr(a.controller, "compensation", None),
                       "feedback": a.stats.feedback, "commands": a.stats.commands,
                       "missed_cycles": a.stats.missed_cycles, "alive_gaps": a.stats.feedback_alive_gaps,
                       "stale_feedback": a.stats.stale_feedback, "feedback_lag_max": a.feedback_lag_max}
        inp = self.input
        return {"state": self.state.value, "reason": self.reason, "time": t, "axes": axes,
                "input": {"accepted": inp.accepted, "dropped": dict(inp.dropped), "clipped": inp.clipped,
                          "fresh": inp.fresh(t), "age": None if inp.last_t is None else t - inp.last_t,
                          "interpolation": inp.cfg.interpolation, "period": inp.period, "latency": inp.latency,
                          "exposure": inp.exposure, "last_refused": inp.last_refused,
                          "signed_frames": None if inp.frame_signatures is None else {
                              "session": inp.session, "sessions_drawn": inp.frame_signatures.sessions}},
                "events": [f"{te:.3f} {e}" for te, e in self.events[-10:]]}


class SupervisedGateway:
    """The gateway core under the supervisor: one core for the runners (real time or lock-step)."""

    def __init__(self, cfg, key: bytes | None = None, draw_session: Callable[[], int] = draw_session):
        """`draw_session`: where signed SETPOINT frames' sessions come from (random; a test's own)."""
        self.input = SetpointInput(cfg, key, draw_session)
        self.supervisor = Supervisor(cfg, self.input)
        self.gateway = GatewayCore(cfg, self.supervisor)
        self.supervisor.bind(self.gateway)
        if cfg.input.source == "can":
            self.gateway.on_setpoint = lambda name, sp, t: self.input.on_axis_setpoint(name, sp.position, sp.counter, t, sp.mac)

    def on_tick(self, t: float):
        self.supervisor.on_tick(t)
        self.gateway.setpoint_session = self.input.session
        return self.gateway.on_tick(t)

    def after_tick(self) -> None:
        self.gateway.after_tick()

    def on_frame(self, frame, t: float):
        return self.gateway.on_frame(frame, t)

    def failsafe(self, t: float):
        return self.gateway.failsafe(t)
