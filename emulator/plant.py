"""Two-mass drive with backlash: the plant's state and parameters, stepped by emulator.physics.

    Jm·ω̇m = Tm − cm·ωm − Fm·sgn(ωm) − Ts
    Jl·ω̇l = Ts − cl·ωl − Fl·sgn(ωl) − Td(t) − Tg(θl)

Both angles are referred to the gearbox output. The state lives in one float array (`x`, indexed
by emulator.physics' names) that the compiled kernel updates in place; this class gives it names,
puts the plant in steady state, and keeps the figures the bench needs and only it can see: time
spent in the gap and the closing speed at every contact.
"""

from __future__ import annotations

import math
from collections import deque
from typing import ClassVar

import numpy as np

from emulator import physics as ph
from gateway.config import LoadConfig, PlantConfig
from emulator.load import LoadTorque

COULOMB_SPEED = ph.COULOMB_SPEED


class Shaft:
    """The shaft's view of the plant: its model's constants and contact state."""

    @property
    def in_contact(self) -> bool:
        """The gap is closed."""
        return bool(self.x[ph.IN_CONTACT])

    @property
    def gap_position(self) -> float:
        """Where inside the gap the shaft sits (θb), rad."""
        return float(self.x[ph.GAP_POSITION])

    def __init__(self, plant: "TwoMassPlant"):
        self.x: np.ndarray = plant.x
        self._p: np.ndarray = plant.p
        self.ks, self.cs, self.alpha = float(plant.p[ph.KS]), float(plant.p[ph.CS]), float(plant.p[ph.ALPHA])

    def reset(self, theta_d: float) -> None:
        ph.shaft_reset(self.x, self._p, theta_d)

    def potential(self, theta_d: float) -> float:
        return float(ph.shaft_potential(self.x, self._p, theta_d))


class TwoMassPlant:
    MAX_CONTACTS: ClassVar[int] = 100_000

    @property
    def theta_m(self) -> float:
        """Motor angle at the output, rad."""
        return float(self.x[ph.THETA_M])

    @theta_m.setter
    def theta_m(self, value: float) -> None:
        self.x[ph.THETA_M] = value

    @property
    def omega_m(self) -> float:
        """Motor speed at the output, rad/s."""
        return float(self.x[ph.OMEGA_M])

    @omega_m.setter
    def omega_m(self, value: float) -> None:
        self.x[ph.OMEGA_M] = value

    @property
    def theta_l(self) -> float:
        """Load angle, rad."""
        return float(self.x[ph.THETA_L])

    @theta_l.setter
    def theta_l(self, value: float) -> None:
        self.x[ph.THETA_L] = value

    @property
    def omega_l(self) -> float:
        """Load speed, rad/s."""
        return float(self.x[ph.OMEGA_L])

    @omega_l.setter
    def omega_l(self, value: float) -> None:
        self.x[ph.OMEGA_L] = value

    @property
    def t(self) -> float:
        """The plant's time, s."""
        return float(self.x[ph.TIME])

    @t.setter
    def t(self, value: float) -> None:
        self.x[ph.TIME] = value

    @property
    def shaft_torque(self) -> float:
        """Ts of the last step, N·m."""
        return float(self.x[ph.SHAFT_TORQUE])

    @shaft_torque.setter
    def shaft_torque(self, value: float) -> None:
        self.x[ph.SHAFT_TORQUE] = value

    @property
    def load_torque(self) -> float:
        """Td + Tg of the last step, N·m."""
        return float(self.x[ph.LOAD_TORQUE])

    @load_torque.setter
    def load_torque(self, value: float) -> None:
        self.x[ph.LOAD_TORQUE] = value

    @property
    def motor_accel(self) -> float:
        """Rad/s²."""
        return float(self.x[ph.MOTOR_ACCEL])

    @motor_accel.setter
    def motor_accel(self, value: float) -> None:
        self.x[ph.MOTOR_ACCEL] = value

    @property
    def load_accel(self) -> float:
        """Rad/s²."""
        return float(self.x[ph.LOAD_ACCEL])

    @load_accel.setter
    def load_accel(self, value: float) -> None:
        self.x[ph.LOAD_ACCEL] = value

    @property
    def time_in_gap(self) -> float:
        """S spent with the gap open."""
        return float(self.x[ph.TIME_IN_GAP])

    @time_in_gap.setter
    def time_in_gap(self, value: float) -> None:
        self.x[ph.TIME_IN_GAP] = value

    @property
    def brake_torque(self) -> float:
        """The holding brake's torque on the motor, last step, N·m."""
        return float(self.x[ph.BRAKE_TORQUE])

    @brake_torque.setter
    def brake_torque(self, value: float) -> None:
        self.x[ph.BRAKE_TORQUE] = value

    @property
    def stop_torque(self) -> float:
        """The end stops' torque on the load, last step, N·m."""
        return float(self.x[ph.STOP_TORQUE])

    @stop_torque.setter
    def stop_torque(self, value: float) -> None:
        self.x[ph.STOP_TORQUE] = value

    @property
    def impact_speed(self) -> float:
        """The fastest the load has met an end stop, rad/s."""
        return float(self.x[ph.IMPACT_SPEED])

    @impact_speed.setter
    def impact_speed(self, value: float) -> None:
        self.x[ph.IMPACT_SPEED] = value

    @property
    def impacts(self) -> int:
        """How many times the load met an end stop."""
        return int(self.x[ph.IMPACTS])

    @property
    def braked(self) -> bool:
        """The brake holds the motor at rest."""
        return bool(self.x[ph.BRAKE_STUCK])

    def __init__(self, cfg: PlantConfig, load: LoadConfig):
        self.cfg = cfg
        self.jm, self.jl = cfg.motor_inertia, cfg.load_inertia
        self.cm, self.cl = cfg.motor_viscous, cfg.load_viscous
        self.fm, self.fl = cfg.motor_coulomb, cfg.load_coulomb
        s = cfg.shaft
        self.x: np.ndarray = ph.plant_state()
        self.p = np.zeros(ph.PLANT_PARAMS)
        model = ph.SHAFT_MODELS[s.model] if s.backlash else ph.SPRING_DAMPER
        for i, v in ((ph.JM, self.jm), (ph.JL, self.jl), (ph.CM, self.cm), (ph.CL, self.cl), (ph.FM, self.fm),
                     (ph.FL, self.fl), (ph.KS, s.stiffness), (ph.CS, s.damping), (ph.ALPHA, s.backlash / 2.0),
                     (ph.MODEL, model), (ph.BRAKE_HOLDING, cfg.brake.holding_torque),
                     (ph.STOP_MIN, -math.inf if cfg.end_stops.min is None else cfg.end_stops.min),
                     (ph.STOP_MAX, math.inf if cfg.end_stops.max is None else cfg.end_stops.max),
                     (ph.STOP_STIFFNESS, cfg.end_stops.stiffness), (ph.STOP_DAMPING, cfg.end_stops.damping)):
            self.p[i] = v
        loads = LoadTorque(load)
        loads.fill(self.p)
        self.steps, self.sines = loads.steps, loads.sines
        self.shaft = Shaft(self)
        self.alpha = self.shaft.alpha
        # (time, closing speed |θ̇d|) at each contact, the latest MAX_CONTACTS: a bench run keeps
        # them all, an emulator running for days does not grow without end
        self.contacts: deque[tuple[float, float]] = deque(maxlen=self.MAX_CONTACTS)
        self._contact_rows = np.zeros((64, 2))
        self.shaft.reset(0.0)

    # ------------------------------------------------------------------ state
    @property
    def twist(self) -> float:
        """θd = θm − θl."""
        return self.theta_m - self.theta_l

    def load(self, t: float, theta: float) -> float:
        """Td(t) + Tg(θ), N·m opposing positive load motion."""
        return float(ph.load_torque(self.p, self.steps, self.sines, t, theta))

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
    def step(self, h: float, motor_torque: float, brake_on: bool = False) -> None:
        """Advance by one sub-step h with the motor torque Tm (and the holding brake applied)."""
        n = ph.plant_step(self.x, self.p, self.steps, self.sines, h, motor_torque, brake_on, self._contact_rows, 0)
        self.note_contacts(n)

    def contact_buffer(self, n_steps: int) -> np.ndarray:
        """Rows for the contacts of n_steps sub-steps (at most one a step)."""
        rows = self._contact_rows
        if rows.shape[0] < n_steps:
            rows = self._contact_rows = np.zeros((n_steps, 2))
        return rows

    def note_contacts(self, n: int) -> None:
        """Keep the `n` contacts the kernel just wrote."""
        rows = self._contact_rows
        for k in range(n):
            self.contacts.append((float(rows[k, 0]), float(rows[k, 1])))
