"""A position that follows a target with limited velocity and acceleration (braking in time to
stop on it), in discrete time. Shared by LinuxCNC-style backlash compensation and the shaping
of motion setpoints."""

from __future__ import annotations

import math


class RampFollower:
    """`bandwidth` ω (rad/s, 0: off) gives the follower a linear zone at the end of its travel: there
    it behaves as a critically damped second-order system, a = ω²·e + 2ω·(v_target − v), instead of
    braking at the full acceleration (where the acceleration limit binds there it overshoots by
    under 1 % of the step). Without it a target that jitters by a few µrad (a quantised
    or noisy reference) keeps the follower switching between ±max_acceleration every step, and
    whatever feeds that acceleration forward turns the jitter into torque."""

    def __init__(self, position: float = 0.0, bandwidth: float = 0.0):
        if bandwidth < 0.0:
            raise ValueError("the ramp's bandwidth must be >= 0")
        self.position, self.velocity, self.acceleration = position, 0.0, 0.0
        self.bandwidth = bandwidth

    def reset(self, position: float, velocity: float = 0.0) -> None:
        self.position, self.velocity, self.acceleration = position, velocity, 0.0

    def step(self, target: float, max_velocity: float, max_acceleration: float, dt: float,
             target_velocity: float = 0.0, target_acceleration: float = 0.0,
             bounds: tuple[float, float] | None = None) -> None:
        """One step toward a target moving at target_velocity (0: a fixed target). In the linear
        zone the target's acceleration is fed forward (a = a_target + ω²·e + 2ω·(v_target − v)),
        so a smooth target within the limits is followed without a lag in its acceleration.
        `bounds` (low, high; None: none): the position never runs past them; toward one the speed is held to
        the one that can still brake to a stop on it (a follower chasing a target that turns near
        a bound would otherwise overshoot past it by its braking distance). Outside them it may
        only move back in."""
        if dt <= 0.0:
            return
        err = target - self.position
        dv = max_acceleration * dt
        brake = _braking_speed(abs(err), dv, max_acceleration)
        w = self.bandwidth
        linear = w and 0.5 * w * abs(err) < brake  # the end of the travel: critically damped at ω
        speed = target_velocity
        if linear:
            # there the step's speed is compared with the target's over the same step (its speed half
            # a step back), and the error with the one left at the end of the step at that speed
            speed = target_velocity - 0.5 * target_acceleration * dt
            ahead = err - speed * dt
            brake, err = 0.5 * w * abs(ahead), ahead
        # (min and max written as conditionals, argument order kept: this runs every cycle of every axis)
        wanted = speed + math.copysign(brake, err)
        wanted = wanted if wanted < max_velocity else max_velocity
        wanted = wanted if wanted > -max_velocity else -max_velocity
        if linear:
            # there the velocity approaches its wanted value at 2ω (a = a_target + ω²·e + 2ω·(v_target − v)),
            # no faster than the acceleration limit and at most the whole way in one step; the
            # speed is compared with the target's a step back (the acceleration is fed forward)
            lead = target_acceleration * dt
            gain = 2.0 * w * dt
            change = (gain if gain < 1.0 else 1.0) * (wanted - lead - self.velocity) + lead
            change = change if change < dv else dv
            rate = self.velocity + (change if change > -dv else -dv)
            rate = rate if rate < max_velocity else max_velocity
            rate = rate if rate > -max_velocity else -max_velocity
        else:
            v = self.velocity
            rate = wanted if wanted > v - dv else v - dv
            rate = rate if rate < v + dv else v + dv
        if bounds is not None:  # (and at most the whole way to a bound in one step)
            low, high = bounds
            up, down = max(0.0, high - self.position), max(0.0, self.position - low)
            rate = min(rate, _braking_speed(up, dv, max_acceleration), up / dt)
            rate = max(rate, -_braking_speed(down, dv, max_acceleration), -down / dt)
        if (not w and not target_velocity and abs(rate * dt) >= abs(err)
                and abs(self.velocity) <= dv):  # lands within a step, slow enough to stop
            self.acceleration = -self.velocity / dt
            self.position, self.velocity = target, 0.0
            return
        self.acceleration = (rate - self.velocity) / dt
        self.velocity = rate
        self.position += rate * dt

    @property
    def at_rest(self) -> bool:
        return self.velocity == 0.0


def _braking_speed(distance: float, dv: float, max_acceleration: float) -> float:
    """The speed from which braking by dv every step ends `distance` ahead (0 at or past it)."""
    if distance <= 0.0:
        return 0.0
    return -0.5 * dv + math.sqrt(0.25 * dv * dv + 2.0 * max_acceleration * distance)
