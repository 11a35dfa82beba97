"""On-line estimate of the play (docs/algorithms.md §2), from the load encoder or from the motor side.

The estimate is d̂+ ≥ 0 ≥ d̂−: where the motor stands relative to the load when the gear is in
contact on the positive or the negative flank, less the elastic twist. The total play is
d̂+ − d̂−. Every update is projected onto 0 ≤ d̂+ − d̂− ≤ max_play, d̂+ ≥ 0 ≥ d̂−; `leakage` pulls
the estimate back toward the configured play and `dead_band` ignores errors below the noise, so
the estimate cannot drift while nothing informative happens.

Load encoder ("model" error): in contact on side s (|T̂| above the threshold, sign s), the
backlash model predicts twist = d̂s + T̂/k̂s; the error e = (θm − θl) − d̂s − T̂/k̂s moves d̂s by
Kb·e (only the active side learns, as in Amara & Bordeneuve-Guibé's Δd̂ = Kb·e·X). "tracking" uses Amara & Bordeneuve-Guibé's
literal error yd − y instead, which also learns the loop's lag and the elastic twist. "fit" trusts
neither the model's stiffness nor its motor inertia: the shaft torque comes from the load side and a
robust fit of the twist on both flanks gives the offsets (gateway.control.flank_fit); d̂± follow
the fit by Kb per sample.

Motor side: the motor runs free across the gap (shaft torque ≈ 0). From the last sample in
contact on one flank to the first on the other, the motor travels the play plus what the load
moved meanwhile (taken as coasting at the speed it had when contact was lost) plus the change
of elastic twist (|T̂a| + |T̂b|)/k̂s. Each complete crossing gives one measurement of the total
play, taken with gain Kb; the centre is not observable from the motor side and stays put.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gateway.config.schema import DriveModelConfig, PlayAdaptationConfig
from gateway.control.base import AxisFeedback
from gateway.control.filters import lag
from gateway.control.flank_fit import FlankFit
from gateway.control.torque_observer import LoadTorqueObserver

REFIT_PERIOD = 1.0  # s between the starts of two flank fits (each spread over some cycles)


@dataclass
class _Contact:
    side: int
    t: float
    motor_position: float
    motor_velocity: float
    torque: float


def resolve_sensor(sensor: str, has_load_encoder: bool) -> str:
    """What `auto` means: the load encoder when there is one, else the configured play, fixed (the
    motor-side estimate is not trusted by default: see the identify scenario)."""
    if sensor == "auto":
        return "load" if has_load_encoder else "none"
    return sensor


class PlayEstimate:
    def __init__(self, play: float, cfg: PlayAdaptationConfig, model: DriveModelConfig,
                 has_load_encoder: bool, dt: float, gravity=None):
        self.cfg, self.model = cfg, model
        self._twist_filter = lag(cfg.filter_time, dt)
        self._twist_primed = False
        self.nominal = play
        sensor = resolve_sensor(cfg.sensor, has_load_encoder)
        if sensor == "load" and not has_load_encoder:
            raise ValueError("adaptation.sensor is 'load' but the axis has no load encoder")
        self.sensor = sensor
        self.plus, self.minus = play / 2.0, -play / 2.0
        self._held: _Contact | None = None  # the last sample in contact on the current flank
        self._arrival: _Contact | None = None  # the first sample on the new flank, not yet confirmed
        self._t = 0.0
        self.flank_fit: FlankFit | None = None
        if sensor == "load" and cfg.error == "fit":
            self._load_torque = LoadTorqueObserver(model, cfg.fit_filter_time, dt, gravity)
            self.flank_fit = FlankFit(int(cfg.memory / dt) + 1, cfg.fit_min_samples,
                                      relative=cfg.fit_relative_threshold)
            self._next_fit = REFIT_PERIOD
            self._last_positions: tuple[tuple[float, float], tuple[float, float]] | None = None

    @property
    def play(self) -> float:
        return self.plus - self.minus

    @property
    def compliance(self) -> float:
        """The shaft's twist per N·m of load-side torque: the flank fit's once it has one (held within
        a factor of two of the model's), else 1/k̂s."""
        model = 1.0 / self.model.stiffness
        fit = self.flank_fit.compliance if self.flank_fit is not None and self.flank_fit.result is not None else None
        if fit is None:
            return model
        return min(max(fit, 0.5 * model), 2.0 * model)

    @property
    def centre(self) -> float:
        return 0.5 * (self.plus + self.minus)

    def side_offset(self, side: int) -> float:
        return self.plus if side > 0 else self.minus

    # ------------------------------------------------------------------ updates
    def update(self, side: int, fb: AxisFeedback, shaft_torque: float, tracking_error: float, dt: float,
               static_torque: float = 0.0) -> None:
        """One sample. side: the flank the compensator schedules (±1, 0 at rest); static_torque (N·m):
        what the model's weight misses, added to the load-side torque that sorts the flank fit's
        samples, not to the torque it fits (gateway.control.static_torque, gateway.control.flank_fit)."""
        self._t += dt
        if self.sensor == "none":
            return
        if self.cfg.leakage:
            k = min(1.0, self.cfg.leakage * dt)
            self.plus += k * (self.nominal / 2.0 - self.plus)
            self.minus += k * (-self.nominal / 2.0 - self.minus)
        fit = self.flank_fit
        if fit is not None:
            if fb.load_position is not None:
                self._fit_flanks(fit, fb, fb.load_position, static_torque)
            self._project()
            return
        contact = self._contact_side(shaft_torque)
        if self.sensor == "load":
            load = fb.load_position
            if load is not None:
                # the measured twist through the same lag as the torque estimate, so the two line up
                twist = self._twist_filter.step(fb.motor_position - load) if self._twist_primed else \
                    self._prime_twist(fb.motor_position - load)
                if contact and contact == side:
                    if self.cfg.error == "tracking":
                        e = tracking_error  # Amara & Bordeneuve-Guibé: Δd̂s = Kb·(yd − y)
                    else:
                        e = twist - self.side_offset(side) - shaft_torque / self.model.stiffness
                    if abs(e) > self.cfg.dead_band:
                        self._move(side, self.cfg.gain * e)
        else:
            self._watch_crossing(contact, fb, shaft_torque)
        self._project()

    def _fit_flanks(self, fit: FlankFit, fb: AxisFeedback, load: float, static_torque: float) -> None:
        motor = fb.motor_position
        last = self._last_positions
        if not fb.fresh and last is not None:
            # a frame of this cycle came late: last cycle's position would put a step into the load's
            # second derivative, so the filters get the positions carried on at their last speeds
            # and the fit does not get the sample
            (m1, l1), (m0, l0) = last
            motor, load = 2.0 * m1 - m0, 2.0 * l1 - l0
        self._last_positions = ((motor, load), last[0] if last is not None else (motor, load))
        torque, twist = self._load_torque.step(load, motor - load)
        # T_L + T̂0 sorts and gates the sample; the fit takes T_L alone (gateway.control.flank_fit)
        if abs(torque + static_torque) > self.cfg.fit_threshold and fb.fresh:
            fit.add(torque, twist, static_torque)
        if fit.busy:
            fit.step()
        elif self._t >= self._next_fit:
            self._next_fit = self._t + REFIT_PERIOD
            fit.start()
        if fit.result is not None:  # the last fit that had both flanks
            k = self.cfg.gain
            self.plus += k * (fit.result[0] - self.plus)
            self.minus += k * (fit.result[1] - self.minus)

    def _prime_twist(self, twist: float) -> float:
        self._twist_filter.reset(twist)
        self._twist_primed = True
        return twist

    def _contact_side(self, torque: float) -> int:
        th = self.cfg.torque_threshold
        return 1 if torque > th else -1 if torque < -th else 0

    def _watch_crossing(self, contact: int, fb: AxisFeedback, torque: float) -> None:
        if not contact:
            self._arrival = None
            return
        held = self._held
        if held is not None and contact != held.side:
            # a new flank counts once the contact has lasted (an impact rings through T̂ for a while)
            if self._arrival is None or self._arrival.side != contact:
                self._arrival = _Contact(contact, self._t, fb.motor_position, fb.motor_velocity, torque)
                return
            first = self._arrival
            if self._t - first.t < self.cfg.contact_time:
                return
            self._arrival = None
            fb_position, torque = first.motor_position, first.torque
            dt = first.t - held.t
            load_travel = held.motor_velocity * dt
            motor_travel = fb_position - held.motor_position
            elastic = (abs(held.torque) + abs(torque)) / self.model.stiffness
            measured = held.side * (load_travel - motor_travel) - elastic
            if 0.0 <= measured <= self.cfg.max_play and dt < 1.0:
                err = measured - self.play
                if abs(err) > self.cfg.dead_band:
                    half = 0.5 * self.cfg.gain * err
                    self.plus += half
                    self.minus -= half
            self._held = _Contact(contact, self._t, fb.motor_position, fb.motor_velocity, torque)
            return
        if held is None or contact == held.side:
            self._held = _Contact(contact, self._t, fb.motor_position, fb.motor_velocity, torque)

    def _move(self, side: int, delta: float) -> None:
        """d̂s += delta (in d̂'s own coordinates: positive moves either flank's offset up)."""
        if side > 0:
            self.plus += delta
        else:
            self.minus += delta

    def _project(self) -> None:
        self.plus, self.minus = max(self.plus, 0.0), min(self.minus, 0.0)
        excess = self.plus - self.minus - self.cfg.max_play
        if excess > 0:
            self.plus -= excess / 2.0
            self.minus += excess / 2.0
        if not (math.isfinite(self.plus) and math.isfinite(self.minus)):
            raise ArithmeticError("play estimate is not finite")
