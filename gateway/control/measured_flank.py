"""The flank the gear rests on, measured with the load encoder, and the offset that puts the load
on its reference there.

Where the torque inverse has faded its compensation out (weak swings, fast reversals), the motor
follows the load's reference and the load sits half the play off it, on whichever flank carries
it: on a slow tilt, a washout's return or a cabin heavier than its springs were set for, that half
play is most of the error, for seconds at a time. No crossing need be planned to take it away:
the load encoder says which flank the gear is on (the twist θm − θl beyond the estimated half
play, for CONTACT_HOLD), and an offset of half the play toward that flank puts the load on its
reference while the gear stays there. It moves only toward the flank the gear is on, so it
pushes the load there and never backs the motor off it (backing off, the gear floated and landed
again on the same flank, up to 1.4 times PID's seat shock on a slow tilt); it moves slowly
(`acceleration`, `speed`), so the load it carries feels no shock; and it grows only where the gear
dwells: once its contacts on a flank have lasted about `dwell` (the gate opens from `dwell` to twice
it, on the longer of the running average of past contacts and the present one), and while the
predicted torque's flank (after its hysteresis) agrees. After a landing on the other flank it
turns toward that one: it never places a crossing.
Light turbulence, where the load floats between short contacts, keeps the plain loop. Sans-I/O:
observe() takes the twist of each cycle, step() the flank the prediction says and the period.
"""

from __future__ import annotations

from gateway.control.ramp import RampFollower
from gateway.control.smooth_steps import smooth_rise

CONTACT_SHARE = 0.95  # of the estimated half play: a twist beyond it is the gear on a flank (the twist
# under load adds T/ks, so a contact reads at or beyond the half play; a floating gear inside it)
CONTACT_HOLD = 0.05  # s on the other flank before it is taken as the flank (a touch is no landing)
DWELL_AVERAGE = 0.5  # weight of the last contact in the running average of contact durations
BANDWIDTH = 0.0  # the offset brakes at full acceleration onto its target (RampFollower): a linear zone overshoots,
# and an offset that only moves toward its flank would stay past the half play


class MeasuredFlank:
    def __init__(self, dwell: float, acceleration: float, speed: float):
        """`dwell` (s; 0: off), `acceleration` (rad/s²) and `speed` (rad/s) of the offset."""
        if dwell < 0.0 or acceleration <= 0.0 or speed <= 0.0:
            raise ValueError("the measured flank's dwell must be >= 0, its acceleration and speed > 0")
        self.dwell, self.acceleration, self.speed = dwell, acceleration, speed
        self.offset = RampFollower(bandwidth=BANDWIDTH)
        self.reset()

    def reset(self) -> None:
        self.flank = 0  # +1, −1: the flank the gear was last seen to land on (0: none yet)
        self._seen, self._seen_for = 0, 0.0  # the flank the twist reads now, and for how long
        self.contact = 0.0  # s the present contact on `flank` has lasted (0: floating)
        self.average_contact = 0.0  # s, the running average of past contacts
        self.offset.reset(0.0)

    @property
    def position(self) -> float:
        """rad: the offset now, to add where the compensation does not place the load."""
        return self.offset.position

    def observe(self, twist: float, half_play: float, dt: float) -> None:
        """This cycle's twist θm − θl less the estimated centre of the play (rad), against the
        estimated half play."""
        if self.dwell <= 0.0 or dt <= 0.0 or half_play <= 0.0:
            return
        reach = CONTACT_SHARE * half_play
        seen = 1 if twist > reach else -1 if twist < -reach else 0
        if seen != self._seen:
            self._seen, self._seen_for = seen, 0.0
        else:
            self._seen_for += dt
        if seen and seen == self.flank:
            self.contact += dt
        elif self.contact > 0.0:  # the contact ended: the gear floats, or has touched the other flank
            self.average_contact += DWELL_AVERAGE * (self.contact - self.average_contact)
            self.contact = 0.0
        if seen and seen != self.flank and self._seen_for >= CONTACT_HOLD:
            self.flank = seen

    def step(self, predicted_flank: int, half_play: float, dt: float) -> float:
        """The offset (rad) after this cycle: toward half the play on the measured flank where the gear
        dwells and the prediction agrees; elsewhere it holds, or, on the other flank, moves toward
        none (each a move toward the flank the gear is on)."""
        if self.dwell <= 0.0:
            return 0.0
        target = 0.0
        if self.flank and predicted_flank == self.flank:
            held = max(self.average_contact, self.contact)
            target = smooth_rise((held - self.dwell) / self.dwell) * self.flank * half_play
        now = self.offset.position
        if self.flank:
            # only ever toward the flank the gear is on: that pushes the load on it; the other way the
            # motor would back off the flank, the gear float and land again
            target = min(max(target, now), half_play) if self.flank > 0 else max(min(target, now), -half_play)
        self.offset.step(target, self.speed, self.acceleration, dt)
        if (self.offset.position - now) * self.flank < 0.0:  # braking past its target, the ramp would
            self.offset.reset(now)  # turn back: it stops there instead (its speed is nil at the turn)
        return self.offset.position
