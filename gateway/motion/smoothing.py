"""The service's reference, smoothed: a critically damped second-order low-pass after the
limited ramp that follows the motion software's stream (motion.reference_bandwidth; off by
default, where input.interpolation = "b-spline" makes the target smooth already; for "hold").
Sans-I/O.

The ramp keeps the reference within the axis' speed and acceleration limits, but it follows a
stream of steps (a target every 1/60 s, held in between) by braking at its full acceleration:
its acceleration switches between ±max_acceleration from one cycle to the next, and every
feed-forward of it (the loop's J·a, a compensator's predicted torque) turns that into torque
chatter. The low-pass x'' = ω²(u − x) − 2ω·x' removes it. Its impulse response is positive with
unit area, so its output stays within the range, the speed and the acceleration of its input:
the limits still hold. It lags 2/ω behind a constant speed (20 ms at 100 rad/s). Each step is
the exact solution for an input that moves at its own speed through the step (as the ramp does).
"""

from __future__ import annotations

from gateway.control.filters import critically_damped

SETTLED = (1e-7, 1e-6)  # rad, rad/s: this close to a resting input, the output is the input


class ReferenceSmoother:
    def __init__(self, bandwidth: float, position: float = 0.0):
        if bandwidth < 0.0:
            raise ValueError("the reference bandwidth must be >= 0")
        self.bandwidth = bandwidth
        self.reset(position)

    def reset(self, position: float, velocity: float = 0.0) -> None:
        self.position, self.velocity, self.acceleration = position, velocity, 0.0

    def step(self, target: float, target_velocity: float, target_acceleration: float, dt: float) -> None:
        """One step toward the input, which reached `target` at the end of the step moving at
        target_velocity all through it (as the ramp moves). With bandwidth 0 the input passes as it is."""
        w = self.bandwidth
        if w == 0.0:
            self.position, self.velocity, self.acceleration = target, target_velocity, target_acceleration
            return
        if dt <= 0.0:
            return
        # e = x − u with u moving at vu: f = e + 2·vu/ω obeys f'' = −ω²f − 2ω·f' (critically damped)
        vu = target_velocity
        start = target - vu * dt
        f, df = critically_damped(self.position - start + 2.0 * vu / w, self.velocity - vu, w, dt)
        e, v = f - 2.0 * vu / w, df + vu
        if vu == 0.0 and abs(e) <= SETTLED[0] and abs(v) <= SETTLED[1]:
            self.position, self.velocity, self.acceleration = target, 0.0, 0.0
            return
        self.position, self.velocity = target + e, v
        self.acceleration = -w * w * e - 2.0 * w * v

    @property
    def at_rest(self) -> bool:
        return self.velocity == 0.0 and self.acceleration == 0.0
