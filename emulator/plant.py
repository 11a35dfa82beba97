"""Two-mass drive with backlash (docs/algorithms.md §1), integrated by semi-implicit Euler.

    Jm·ω̇m = Tm − cm·ωm − Fm·sgn(ωm) − Ts
    Jl·ω̇l = Ts − cl·ωl − Fl·sgn(ωl) − Td(t) − Tg(θl)

Both angles are referred to the gearbox output. Coulomb friction uses a smooth sign
(tanh(ω/ω_ε)) so the integration has no chattering at rest. The plant also keeps the figures the
bench needs and only it can see: time spent in the gap and the closing speed at every contact.
"""

from __future__ import annotations

import math
from collections import deque

from gateway.config import LoadConfig, PlantConfig
from emulator.load import LoadTorque
from emulator.shaft import make_shaft

COULOMB_SPEED = 1e-3  # rad/s, ω_ε of the smooth Coulomb sign


class TwoMassPlant:
    MAX_CONTACTS = 100_000

    def __init__(self, cfg: PlantConfig, load: LoadConfig):
        self.cfg = cfg
        self.jm, self.jl = cfg.motor_inertia, cfg.load_inertia
        self.cm, self.cl = cfg.motor_viscous, cfg.load_viscous
        self.fm, self.fl = cfg.motor_coulomb, cfg.load_coulomb
        self.shaft = make_shaft(cfg.shaft)
        self.alpha = self.shaft.alpha
        self.load = LoadTorque(load)
        self.theta_m = self.omega_m = self.theta_l = self.omega_l = 0.0
        self.shaft_torque = 0.0
        self.load_torque = 0.0
        self.motor_accel = self.load_accel = 0.0
        self.time_in_gap = 0.0
        # (time, closing speed |θ̇d|) at each contact, the latest MAX_CONTACTS: a bench run keeps
        # them all, an emulator running for days does not grow without end
        self.contacts: deque[tuple[float, float]] = deque(maxlen=self.MAX_CONTACTS)
        self.t = 0.0
        self.shaft.reset(0.0)

    # ------------------------------------------------------------------ state
    @property
    def twist(self) -> float:
        """θd = θm − θl."""
        return self.theta_m - self.theta_l

    def settle(self, position: float, speed: float = 0.0, t: float = 0.0) -> float:
        """Put the plant in steady state at this load position and speed; return the motor torque
        that holds it there."""
        ts = self.cl * speed + self.fl * math.tanh(speed / COULOMB_SPEED) + self.load(t, position)
        if ts > 0.0:
            twist = self.alpha + ts / self.shaft.ks
        elif ts < 0.0:
            twist = -self.alpha + ts / self.shaft.ks
        else:
            twist = 0.0
        self.theta_l, self.omega_l = position, speed
        self.theta_m, self.omega_m = position + twist, speed
        self.shaft.reset(twist)
        self.shaft_torque = ts
        self.load_torque = ts - self.cl * speed
        self.motor_accel = self.load_accel = 0.0
        self.t = t
        return ts + self.cm * speed + self.fm * math.tanh(speed / COULOMB_SPEED)

    def energy(self) -> float:
        """Kinetic plus shaft potential energy, J."""
        return (0.5 * self.jm * self.omega_m ** 2 + 0.5 * self.jl * self.omega_l ** 2
                + self.shaft.potential(self.twist))

    # ------------------------------------------------------------- integrate
    def step(self, h: float, motor_torque: float) -> None:
        """Advance by one sub-step h with the motor torque Tm."""
        wm, wl = self.omega_m, self.omega_l
        shaft = self.shaft
        was_in_contact = shaft.in_contact
        ts = shaft.torque(self.theta_m - self.theta_l, wm - wl, h)
        t = self.t + h
        tl = self.load(t, self.theta_l)
        fm = self.fm * math.tanh(wm / COULOMB_SPEED) if self.fm else 0.0
        fl = self.fl * math.tanh(wl / COULOMB_SPEED) if self.fl else 0.0
        am = (motor_torque - self.cm * wm - fm - ts) / self.jm
        al = (ts - self.cl * wl - fl - tl) / self.jl
        wm += h * am
        wl += h * al
        self.omega_m, self.omega_l = wm, wl
        self.theta_m += h * wm
        self.theta_l += h * wl
        self.shaft_torque, self.load_torque = ts, tl
        self.motor_accel, self.load_accel = am, al
        self.t = t
        if shaft.in_contact:
            if not was_in_contact:
                self.contacts.append((t, abs(wm - wl)))
        else:
            self.time_in_gap += h
