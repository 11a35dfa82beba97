"""The three shaft models of docs/algorithms.md §1: torque through a shaft with a gap of ±alpha.

Each model is advanced once per physics sub-step with the difference angle θd = θm − θl and its
rate, and returns the shaft torque Ts. `in_contact` tells whether the gap is closed;
`gap_position` is where inside the gap the shaft sits (θb).
"""

from __future__ import annotations

import math

from gateway.config import ShaftConfig


class DeadZoneShaft:
    """Ts = ks·D(θd) (+ cs·θ̇d while in contact), eq. 1.6-1.7. Damping can pull across the gap."""

    def __init__(self, stiffness: float, damping: float, alpha: float):
        self.ks, self.cs, self.alpha = stiffness, damping, alpha
        self.in_contact = False
        self.gap_position = 0.0

    def reset(self, theta_d: float) -> None:
        self.in_contact = abs(theta_d) > self.alpha
        self.gap_position = max(-self.alpha, min(self.alpha, theta_d))

    def torque(self, theta_d: float, omega_d: float, h: float) -> float:
        a = self.alpha
        if theta_d > a:
            self.in_contact, self.gap_position = True, a
            return self.ks * (theta_d - a) + self.cs * omega_d
        if theta_d < -a:
            self.in_contact, self.gap_position = True, -a
            return self.ks * (theta_d + a) + self.cs * omega_d
        self.in_contact, self.gap_position = False, theta_d
        return 0.0

    def potential(self, theta_d: float) -> float:
        phi = theta_d - self.alpha if theta_d > self.alpha else theta_d + self.alpha if theta_d < -self.alpha else 0.0
        return 0.5 * self.ks * phi * phi


class PhysicalShaft:
    """Nordin-Gutman exact backlash (eq. 1.1-1.5): a gap state θb in [−α, α].

    Inside the gap the twist e = θd − θb relaxes as ė = −(ks/cs)·e, which is integrated exactly
    (eq. 1.4), so the model stays stable for any cs, and tends to the dead zone as cs → 0.
    The shaft only ever pushes: contact on a side lasts while its torque has that side's sign.
    """

    def __init__(self, stiffness: float, damping: float, alpha: float):
        self.ks, self.cs, self.alpha = stiffness, damping, alpha
        self.side = 0  # +1 / -1 in contact on that side, 0 in the gap
        self.in_contact = False
        self.e = 0.0  # θd − θb while in the gap
        self.gap_position = 0.0

    def reset(self, theta_d: float) -> None:
        a = self.alpha
        self.side = 1 if theta_d > a else -1 if theta_d < -a else 0
        self.in_contact = self.side != 0
        self.gap_position = max(-a, min(a, theta_d))
        self.e = 0.0

    def torque(self, theta_d: float, omega_d: float, h: float) -> float:
        a, ks, cs = self.alpha, self.ks, self.cs
        side = self.side
        if side > 0:
            tc = ks * (theta_d - a) + cs * omega_d
            if tc >= 0.0:
                return tc
            self.side, self.e, self.in_contact = 0, theta_d - a, False
        elif side < 0:
            tc = ks * (theta_d + a) + cs * omega_d
            if tc <= 0.0:
                return tc
            self.side, self.e, self.in_contact = 0, theta_d + a, False
        else:
            self.e = self.e * math.exp(-ks / cs * h) if cs > 0.0 else 0.0
        theta_b = theta_d - self.e
        if theta_b > a:
            self.side, self.gap_position, self.in_contact = 1, a, True
            return max(0.0, ks * (theta_d - a) + cs * omega_d)
        if theta_b < -a:
            self.side, self.gap_position, self.in_contact = -1, -a, True
            return min(0.0, ks * (theta_d + a) + cs * omega_d)
        self.gap_position = theta_b
        return 0.0

    def potential(self, theta_d: float) -> float:
        phi = theta_d - self.gap_position if self.side else self.e
        return 0.5 * self.ks * phi * phi


class ElastoBacklashShaft:
    """Modelica ElastoBacklash: spring beyond the play, damping limited so that contact torque
    starts at zero (no damping jump at impact) and never pulls."""

    def __init__(self, stiffness: float, damping: float, alpha: float):
        self.ks, self.cs, self.alpha = stiffness, damping, alpha
        self.in_contact = False
        self.gap_position = 0.0

    def reset(self, theta_d: float) -> None:
        self.torque(theta_d, 0.0, 0.0)

    def torque(self, theta_d: float, omega_d: float, h: float) -> float:
        a = self.alpha
        if theta_d > a:
            tc, td = self.ks * (theta_d - a), self.cs * omega_d
            tau = max(0.0, tc + min(tc, td))
            self.gap_position = a
        elif theta_d < -a:
            tc, td = self.ks * (theta_d + a), self.cs * omega_d
            tau = min(0.0, tc + max(tc, td))
            self.gap_position = -a
        else:
            tau = 0.0
            self.gap_position = theta_d
        self.in_contact = tau != 0.0
        return tau

    potential = DeadZoneShaft.potential


class SpringDamperShaft:
    """No play: Ts = ks·θd + cs·θ̇d, pushing and pulling. Every model with zero play is this one."""

    def __init__(self, stiffness: float, damping: float, alpha: float = 0.0):
        self.ks, self.cs, self.alpha = stiffness, damping, 0.0
        self.in_contact = True
        self.gap_position = 0.0

    def reset(self, theta_d: float) -> None:
        pass

    def torque(self, theta_d: float, omega_d: float, h: float) -> float:
        return self.ks * theta_d + self.cs * omega_d

    def potential(self, theta_d: float) -> float:
        return 0.5 * self.ks * theta_d * theta_d


SHAFT_MODELS = {"dead_zone": DeadZoneShaft, "physical": PhysicalShaft, "elasto_backlash": ElastoBacklashShaft}


def make_shaft(cfg: ShaftConfig):
    if cfg.backlash == 0.0:
        return SpringDamperShaft(cfg.stiffness, cfg.damping)
    return SHAFT_MODELS[cfg.model](cfg.stiffness, cfg.damping, cfg.backlash / 2.0)
