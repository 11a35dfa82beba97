"""What a lock-step run records at each of the gateway's cycles: one row per axis of the reference,
the true angles and speeds, the gap, the shaft torque, the load acceleration and what the
compensator holds, values only a simulation can see. Compiled with the control path: it runs once
per axis-cycle of every bench run."""

from __future__ import annotations

from array import array
from typing import Mapping

from gateway.axis.axis import Axis
from emulator.core import EmulatorCore

CHANNELS = ("t", "ref_position", "ref_velocity", "theta_m", "omega_m", "theta_l", "omega_l", "twist",
            "gap_position", "in_contact", "shaft_torque", "motor_torque", "command", "load_accel",
            "motor_ref", "weight", "play_plus", "play_minus")
NAN = float("nan")


def probe(controller: object) -> tuple[object, object, object, object]:
    """What a compensator holds, for plots: the motor-side reference it made, the switching weight v,
    the play estimate d̂+, d̂− (NaN where the controller has none). Taken as they are (a plug-in's
    may hold an int, or None): the row makes them floats (as_float)."""
    motor_ref = getattr(controller, "motor_reference", None)
    est = getattr(controller, "estimate", None)
    return (motor_ref.position if motor_ref is not None else NAN, getattr(controller, "weight", NAN),
            est.plus if est is not None else NAN, est.minus if est is not None else NAN)


def as_float(value: object) -> float:
    """A probed value as the trace stores it: a float, NaN for None (as numpy's float arrays take them)."""
    return NAN if value is None else float(value)  # type: ignore[arg-type]


class TraceRows:
    """The rows of one run, by axis: `on_tick` is the lock-step runner's tick hook; at each of the
    gateway's ticks (its node `gateway_index` in the runner) it brings the emulator to that time
    and takes a row of every axis of the gateway's `axes`. An axis' rows are one flat array of
    doubles, CHANNELS after CHANNELS (the trace's array is made from it without a conversion)."""

    def __init__(self, axes: Mapping[str, Axis], emulator: EmulatorCore, gateway_index: int):
        self.emulator = emulator
        self.gateway_index = gateway_index
        self.rows: dict[str, array] = {name: array("d") for name in axes}
        self._axes = [(self.rows[name], axis, emulator.by_name[name]) for name, axis in axes.items()]

    def on_tick(self, idx: int, t: float) -> None:
        if idx != self.gateway_index:
            return
        self.emulator.advance_to(t)
        for rows, a, d in self._axes:
            p = d.plant
            ref = a.reference
            motor_ref, weight, play_plus, play_minus = probe(a.controller)
            rows.extend((t, ref.position, ref.velocity, p.theta_m, p.omega_m, p.theta_l, p.omega_l,
                         p.twist, p.shaft.gap_position, float(p.shaft.in_contact), p.shaft_torque,
                         d.motor_torque, a.torque, p.load_accel, as_float(motor_ref), as_float(weight),
                         as_float(play_plus), as_float(play_minus)))
