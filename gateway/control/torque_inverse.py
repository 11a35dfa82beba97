"""Torque-scheduled backlash inverse for spring-balanced inertial axes.

With the weight balanced, the flank the gear rests on follows the sign of the shaft torque the
load needs, T̂s = Ĵl·ÿd + ĉl·ẏd + F̂l·sgn(ẏd) + Tg(yd) + T̂0, which reverses mid-stroke with the
acceleration, not with the velocity. T̂0 is the static torque the model's weight and balance miss
(a pilot heavier or lighter than the springs were set for), learnt from what the loop holds
(static_torque.py); it also sorts the play estimate's samples onto their flanks. The motor-side reference is

    zd = yd + ĉ + ĥ·S(T̂s,ahead / band) + T̂s/k̂s        (ĉ centre, ĥ half of the estimated play)

with S a C¹ step (zero slope at both ends), so the motor crosses the gap smoothly and meets the
other flank at nearly zero relative speed: the soft landing. T̂s,ahead looks `anticipation`
ahead: the smooth part of T̂s (all but the load's Coulomb term) extrapolated by its rate (through
a low-pass of `rate_filter_time`), plus the Coulomb term at the velocity the reference will have
then (a step where the velocity reverses is placed in time, not read as a rate), shifted by
`hysteresis` towards the flank last reached
(the gear stays on it until the torque is that far past zero). Where the predicted torque's
swings stay weak (their envelope below `weak_torque`) the compensation fades out toward the plain
loop: crossing the play for a reversal of a few N·m costs the motor's inertia more torque and
shock than the floating load does. Where the predicted torque reverses faster than the loop can place
a crossing (its characteristic frequency above `max_torque_frequency`: broadband turbulence) the
whole compensation, twist and Coulomb feed-forward included, fades out and the controller is the
plain PID with the model's feed-forward, unless every recent reversal swung at least
`strong_reversal` (a regular fast motion, whose crossings the anticipation places in time; among
turbulence's reversals some are always weak). It also starts so after every reset, and fades in
as the motion shows it is slow enough, or strong enough. The band widens to |dT̂s/dt|·crossing_time/2 when the torque
changes fast, so a crossing never asks for more motor acceleration than that time allows; it
is frozen while a crossing is under way. The offset zd − yd then passes a ramp limited in speed
and acceleration, so no reference (a motion input's steps included) asks for an unbounded
feed-forward. The position loop follows zd with the motor-side
feed-forward Ĵm·z̈d + ĉm·żd + F̂m·sgn(żd) + T̂s (the loop's own feed-forward gains are not used),
plus, where `inertia` is enabled, ΔĴ·ÿd from the on-line inertia correction (inertia_correction.py),
which also scales the model's Coulomb frictions F̂l and F̂m, in T̂s and in the feed-forward alike.
Where the compensation has faded on weak swings, a `preload` keeps the shaft torque on its flank at
what it has carried there while the predicted torque dwells near zero without reversing (at a
reversal of the velocity the load's friction flips; on a cabin heavier than its springs were set
for the torque drops without reversing, and a gear fed exactly the prediction floated off its
flank and landed). With a load encoder, the share the prediction does not compensate
(1 − reach·authority) follows the flank the encoder measures where the gear dwells on it
(measured_flank.py): half the play toward that flank, moved slowly and only toward it.
"""

from __future__ import annotations

import dataclasses
import math

from gateway.config.schema import TorqueInverseConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.compensated import CompensatedPosition
from gateway.control.inertia_correction import InertiaCorrection
from gateway.mechanics.gravity import GravityTorque
from gateway.control.play_estimate import PlayEstimate
from gateway.control.measured_flank import MeasuredFlank
from gateway.control.ramp import RampFollower
from gateway.control.smooth_steps import smooth_rise, smooth_step
from gateway.control.static_torque import StaticTorque
from gateway.control.torque_observer import load_friction, load_torque, observer_for
from gateway.control.torque_reversals import ReversalStrength, TorqueFrequency


class TorqueInverse(CompensatedPosition):
    def __init__(self, cfg: TorqueInverseConfig, dt: float, has_load_encoder: bool):
        super().__init__(dataclasses.replace(cfg.loop, velocity_ff=0.0, acceleration_ff=0.0))
        self.cfg, self.m = cfg, cfg.model
        self.gravity = GravityTorque(cfg.gravity)
        self.estimate = PlayEstimate(cfg.play, cfg.adaptation, cfg.model, has_load_encoder, dt, self.gravity)
        self.observer = observer_for(cfg.model, cfg.adaptation.filter_time, dt)
        self.inertia = InertiaCorrection(cfg.inertia, cfg.model) if cfg.inertia.enabled else None
        self.static = StaticTorque(cfg.static_torque_time, cfg.max_static_torque)
        self.flank = MeasuredFlank(cfg.flank_dwell, cfg.flank_acceleration, cfg.flank_speed)
        self._release = 0.5 * min(cfg.preload, cfg.band)  # N·m: r, the preload's release (see _preload)
        self.reset_shaper()

    def reset_shaper(self) -> None:
        self._planned: tuple[Reference, float, tuple[Reference, float, int]] | None = None  # prepare()'s
        self.observer.reset()
        self._last_ts: float | None = None
        self._rate = 0.0  # dT̂s/dt, N·m/s, through rate_filter_time
        self.offset_ramp = RampFollower(bandwidth=self.cfg.offset_bandwidth)
        self._primed = False  # the offset ramp starts where the first offset is
        self._band: float | None = None  # frozen while crossing
        self._side = 0  # the flank last reached (+1, −1; 0: none yet): hysteresis holds it
        self._envelope: float | None = None  # peak |predicted torque − static|, decaying over fade_time
        self.authority = 1.0  # share of the play compensated (fades out where the torque's swings are weak)
        self.frequency = TorqueFrequency.of(self.cfg)
        self.strength = ReversalStrength.of(self.cfg)
        self.reach = 0.0  # share of the whole compensation (fades out where the torque reverses too fast)
        if self.inertia is not None:
            self.inertia.reset()
        self.static.reset()
        self.flank.reset()
        self._friction_scale, self._model = 1.0, self.m  # the model with the correction's friction scale
        self.preload_torque = 0.0  # N·m the feed-forward added last cycle to hold the flank
        self._pressed = 0  # the flank the preload holds (+1, −1; 0: none yet)
        self._pressed_peak = 0.0  # N·m: the most torque on that flank since it was taken
        self._pressed_time = 0.0  # s since it was taken

    def _scaled_model(self):
        """The model, its Coulomb frictions scaled as the on-line correction has learnt (as it is
        without one)."""
        k = 1.0 if self.inertia is None else self.inertia.friction_scale
        if k != self._friction_scale:
            self._friction_scale = k
            self._model = dataclasses.replace(self.m, motor_coulomb=k * self.m.motor_coulomb,
                                              load_coulomb=k * self.m.load_coulomb)
        return self._model

    def _fade(self, ahead: float, dt: float) -> None:
        """The authority from how strong the predicted torque's swings are: its envelope (the peak of
        |T̂s − T̂0|, decaying with fade_time: the static torque learnt is no swing) against weak_torque:
        1 at or above it, 0 at half of it, a smooth step between; the authority follows with the same
        time constant."""
        c = self.cfg
        k = min(1.0, dt / c.fade_time)
        swing = abs(ahead - self.static.value)
        env = self._envelope = swing if self._envelope is None else max(swing, self._envelope * (1.0 - k))
        u = (env - 0.5 * c.weak_torque) / (0.5 * c.weak_torque)
        self.authority += k * (smooth_rise(u) - self.authority)

    def _reach(self, ts: float, dt: float) -> float:
        """Share of the whole compensation from how fast the predicted torque reverses: 1 while its
        characteristic frequency stays at or below max_torque_frequency, 0 at 1.25 times it, a smooth
        step between; or, whatever the frequency, 1 while every recent reversal swung at least
        strong_reversal, 0 where one swung half of it. It follows with fade_time, from 0 after a
        reset (the plain loop until the motion shows it is slow enough, or strong and regular
        enough). max_torque_frequency 0: always 1."""
        c = self.cfg
        if c.max_torque_frequency <= 0.0:
            self.reach = 1.0
            return 1.0
        w = self.frequency.step(ts, dt)
        target = 1.0 - smooth_rise((w - c.max_torque_frequency) / (0.25 * c.max_torque_frequency))
        if c.strong_reversal > 0.0:
            weakest = self.strength.step(ts, dt)
            target = max(target, smooth_rise((weakest - 0.5 * c.strong_reversal) / (0.5 * c.strong_reversal)))
        self.reach += min(1.0, dt / c.fade_time) * (target - self.reach)
        return self.reach

    @property
    def compensation(self) -> float:
        """The share of the play compensated now (0: the plain loop, 1: all of it): the fast-reversal
        fade times the weak-torque one."""
        return self.reach * (self.authority if self.cfg.weak_torque > 0.0 else 1.0)

    def predicted_shaft_torque(self, ref: Reference) -> float:
        """T̂s of the reference: the model's, with the static torque it misses as learnt so far."""
        return (load_torque(self._scaled_model(), self.gravity, ref.position, ref.velocity, ref.acceleration)
                + self.static.value)

    def prepare(self, reference: Reference, dt: float) -> None:
        """This cycle's reference is known before its feedback: the part of shape() that needs
        nothing else (the predicted torque, the fades, the crossing, the offset's ramp, the
        feed-forward) is done now, off the path from a FEEDBACK to its COMMAND. The next step()
        uses it if it is given this same reference object and dt, and plans anew otherwise."""
        self._planned = (reference, dt, self._plan(reference, dt))

    def shape(self, reference: Reference, feedback: AxisFeedback, dt: float) -> tuple[Reference, float]:
        planned, self._planned = self._planned, None
        if planned is not None and planned[0] is reference and planned[1] == dt:
            motor, feedforward, side = planned[2]
        else:
            motor, feedforward, side = self._plan(reference, dt)
        self._learn(reference, feedback, side, dt)
        return motor, feedforward

    def _plan(self, reference: Reference, dt: float) -> tuple[Reference, float, int]:
        """(motor-side reference, feed-forward, the flank the torque says: ±1, 0 crossing) from the
        reference and what the estimate and the loop had learnt by the last cycle."""
        c, m, est = self.cfg, self._scaled_model(), self.estimate
        held = self._held()  # last cycle's, before this cycle's preload is worked out
        self.static.step(held, dt)  # what the loop held last cycle, the weight the model missed
        ts = self.predicted_shaft_torque(reference)
        # the load's Coulomb friction steps where the reference's velocity reverses: that step is not
        # a rate to extrapolate (it would flip the flank for a torque that never reverses), it is
        # placed at its own time ahead, from the velocity the reference will have then
        load_sign = math.tanh(reference.velocity / m.coulomb_speed)
        smooth = ts - m.load_coulomb * load_sign  # less load_friction(m, reference.velocity)
        raw = 0.0 if self._last_ts is None or dt <= 0.0 else (smooth - self._last_ts) / dt
        self._last_ts = smooth
        k = 1.0 if c.rate_filter_time <= 0.0 else min(1.0, dt / c.rate_filter_time)
        rate = self._rate = self._rate + k * (raw - self._rate)
        velocity_ahead = reference.velocity + c.anticipation * reference.acceleration
        ahead = smooth + c.anticipation * rate + load_friction(m, velocity_ahead)
        reach = self._reach(ts, dt)
        band = self._band if self._band is not None else max(c.band, 0.5 * abs(rate) * c.crossing_time)
        x = (ahead + self._side * c.hysteresis) / band
        self._band = band if abs(x) < 1.0 else None
        s = smooth_step(x)
        if abs(x) >= 1.0:
            self._side = 1 if x > 0 else -1
        side = 1 if s >= 1.0 else -1 if s <= -1.0 else 0  # the flank the torque says (the estimate learns there)
        if c.weak_torque > 0.0:
            self._fade(ahead, dt)
            s *= self.authority
        preload = self._preload(ts, reach, dt) if c.preload > 0.0 else 0.0
        half = 0.5 * est.play
        # the share the prediction does not compensate (1 − reach·authority) follows the measured flank
        measured = self.flank.step(self._side, half, dt)
        offset = est.centre + reach * (half * s + ts * est.compliance) + (1.0 - reach * self.authority) * measured
        ramp = self.offset_ramp
        if not self._primed:
            ramp.reset(offset)
            self._primed = True
        ramp.step(offset, c.max_offset_speed, c.max_offset_acceleration, dt)
        motor = Reference(reference.position + ramp.position, reference.velocity + ramp.velocity,
                          reference.acceleration + ramp.acceleration)
        motor_coulomb = reach * m.motor_coulomb * math.tanh(motor.velocity / m.coulomb_speed)
        coulomb = (reach - 1.0) * m.load_coulomb * load_sign  # faded: none
        feedforward = (m.motor_inertia * motor.acceleration + m.motor_viscous * motor.velocity
                       + motor_coulomb + ts + coulomb + preload)
        if self.inertia is not None:  # the loop's output last cycle: the inertia (and friction) the model missed
            correction = self.inertia.step(reference, held, self.compensation, dt,
                                           friction_fed=motor_coulomb + reach * m.load_coulomb * load_sign)
            feedforward += correction * reference.acceleration
        return motor, feedforward, side

    def _preload(self, ts: float, reach: float, dt: float) -> float:
        """The torque added to the feed-forward so that the shaft keeps the torque it has carried on the
        flank it is pressed on (σ), up to P = `preload`: F − σ·T̂s while σ·T̂s is under F, with F the
        smaller of P and the most σ·T̂s has been since σ was taken less r = min(P, band)/2. It lets
        go by a smooth step as the predicted torque reverses, fully where it is r past zero the
        other way; there σ changes and F starts from what the torque is then, so the term is
        continuous. It takes hold only on a flank kept for half of fade_time (fully after all of
        it), so a torque that reverses faster than that is let go at each reversal, never held.
        It applies where the compensation has faded (1 − authority) and the fade on fast
        reversals has not (reach): where the inverse crosses the play, it places the crossing
        itself."""
        c, release = self.cfg, self._release
        if not self._pressed or self._pressed * ts <= -release:
            self._pressed = 1 if ts >= 0.0 else -1
            self._pressed_peak = self._pressed_time = 0.0
        self._pressed_time += dt
        sigma = self._pressed
        u = sigma * ts
        self._pressed_peak = max(self._pressed_peak, u)
        floor = min(c.preload, self._pressed_peak - release)
        extra = 0.0
        if u < floor:
            held = smooth_rise(self._pressed_time / (0.5 * c.fade_time) - 1.0)
            extra = sigma * (floor - u) * smooth_rise((u + release) / release) * held * reach * (1.0 - self.authority)
        self.preload_torque = extra
        return extra

    def _held(self) -> float | None:
        """What the feed-forward missed last cycle: the loop's output, plus the preload the
        feed-forward added beyond the model (the loop gives it back, and it is no weight)."""
        if self.loop_output is None:
            return None
        return self.loop_output + self.preload_torque

    def _learn(self, reference: Reference, feedback: AxisFeedback, side: int, dt: float) -> None:
        """The feedback's part: the torque observer and the play estimate (on the flank the torque
        says; while crossing, the motor-side source watches)."""
        est = self.estimate
        shaft = self.observer.step(feedback.last_torque, feedback.motor_velocity)
        tracking = 0.0
        if side:
            tracking = reference.position - (feedback.load_position if feedback.load_position is not None
                                             else feedback.motor_position)
        est.update(side, feedback, shaft, tracking, dt, self.static.value)
        if feedback.load_position is not None:
            self.flank.observe(feedback.motor_position - feedback.load_position - est.centre, 0.5 * est.play, dt)
