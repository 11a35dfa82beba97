"""After any fault the emulated cabin comes to rest within its end stops: on its brake, or, with
no brake, against a stop. The default machine in lock-step, following its cue when the fault
comes, then left alone for a few seconds."""

from __future__ import annotations

import dataclasses

import pytest

from gateway.config import load_preset
from harness import Machine

CFG = load_preset("motion-base-3dof")


def without_brake(cfg):
    axes = {n: dataclasses.replace(a, plant=dataclasses.replace(
        a.plant, brake=dataclasses.replace(a.plant.brake, holding_torque=0.0))) for n, a in cfg.axes.items()}
    return dataclasses.replace(cfg, axes=axes)


FAULTS = {
    "drive fault": dict(faults=["drive_fault:axis=front@2.0"]),
    "gateway killed": dict(gateway_silent_after=2.0),
    "bus off": dict(faults=["bus_off:axis=rear_left@2.0"]),
    "encoder jump": dict(faults=["encoder_jump:axis=rear_right,step=0.05@2.0"]),
}


def at_rest(m, braked: bool):
    for d in m.emulator.drives.values():
        p = d.plant
        stops = d.cfg.plant.end_stops
        assert stops.min - 0.01 < p.theta_l < stops.max + 0.01, (d.name, p.theta_l)
        assert abs(p.omega_l) < 0.01, (d.name, p.omega_l)  # the gear's light damping rings down slowly
        if braked:
            assert d.brake_on and p.braked and p.omega_m == 0.0, d.name


@pytest.mark.parametrize("fault", FAULTS, ids=list(FAULTS))
def test_after_a_fault_the_cabin_rests_on_its_brakes_where_it_stood(fault):
    m = Machine(CFG, **FAULTS[fault], seed=1)
    m.gateway.enable(0.0)
    m.run(2.0)
    before = {d.name: d.plant.theta_l for d in m.emulator.drives.values()}
    m.run(6.0)
    faulted = [d for d in m.emulator.drives.values() if d.state.name != "ENABLED"]
    assert faulted, "the fault disabled at least one drive"
    for d in faulted:
        # the brake holds within its delay: the cabin moves only within the play and its engage time
        assert abs(d.plant.theta_l - before[d.name]) < 0.02, d.name
    if fault == "gateway killed":
        at_rest(m, braked=True)


def test_a_balanced_cabin_with_no_brake_stays_where_friction_holds_it():
    m = Machine(without_brake(CFG), gateway_silent_after=2.0)
    m.gateway.enable(0.0)
    m.run(12.0)
    at_rest(m, braked=False)


def test_an_unbalanced_bar_with_no_brake_falls_onto_its_end_stop_and_rests_there():
    """The ENSICA bench's bar (490 N·m of unbalanced weight): killed gateway, no brake, it falls
    to its lower stop, is met at a recorded speed, and rests against it."""
    cfg = without_brake(load_preset("ensica-bench"))
    m = Machine(cfg, gateway_silent_after=2.0)
    m.gateway.enable(0.0)
    m.run(12.0)
    at_rest(m, braked=False)
    d = m.emulator.by_name["bar"]
    assert d.plant.impacts >= 1 and 0.1 < d.plant.impact_speed < 10.0
    assert d.plant.theta_l == pytest.approx(d.cfg.plant.end_stops.min, abs=0.005)


def test_with_its_brake_the_bar_stops_near_where_it_stood():
    """Moving at 0.24 rad/s when the gateway dies, the bar falls for the drive's command
    timeout and the brake's engage time (0.1 s), the brake slips briefly as it catches the
    weight, and the bar rings down on the gear, held."""
    m = Machine(load_preset("ensica-bench"), gateway_silent_after=2.0)
    m.gateway.enable(0.0)
    m.run(2.0)
    before = m.emulator.by_name["bar"].plant.theta_l
    m.run(20.0)
    at_rest(m, braked=True)
    d = m.emulator.by_name["bar"]
    assert d.plant.impacts == 0 and abs(d.plant.theta_l - before) < 0.1
