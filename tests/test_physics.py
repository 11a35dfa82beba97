"""The emulator's mechanics against closed forms (docs/algorithms.md §1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulator.actuator import TorqueActuator
from emulator.plant import TwoMassPlant
from gateway.config import GravityConfig, LoadConfig, PlantConfig, ShaftConfig, TorqueSine, TorqueStep
from emulator.load import LoadTorque

MODELS = ("dead_zone", "physical", "elasto_backlash")
H = 2e-5


def plant(model="physical", ks=3300.0, cs=0.0, play=0.1, jm=0.4, jl=5.6, cm=0.0, cl=0.0, load=None):
    cfg = PlantConfig(motor_inertia=jm, load_inertia=jl, motor_viscous=cm, load_viscous=cl,
                      shaft=ShaftConfig(model=model, stiffness=ks, damping=cs, backlash=play))
    return TwoMassPlant(cfg, load or LoadConfig())


@pytest.mark.parametrize("model", MODELS)
def test_static_twist_is_torque_over_stiffness_beyond_the_gap(model):
    torque = 200.0
    p = plant(model, cs=20.0, load=LoadConfig(steps=(TorqueStep(torque=torque),)))
    for _ in range(int(3.0 / H)):
        p.step(H, torque)  # motor torque balanced by the load torque: the internal motion decays
    assert p.twist == pytest.approx(p.alpha + torque / 3300.0, rel=1e-4)
    assert p.shaft_torque == pytest.approx(torque, rel=1e-4)


@pytest.mark.parametrize("model", MODELS)
def test_locked_two_mass_oscillates_at_its_natural_frequency(model):
    ks, jm, jl = 3300.0, 0.4, 5.6
    p = plant(model, ks=ks, play=0.0, jm=jm, jl=jl)
    p.theta_m = 0.01  # initial twist, zero momentum
    crossings, last, t = [], p.twist, 0.0
    while len(crossings) < 11:
        p.step(H, 0.0)
        t += H
        if (p.twist > 0) != (last > 0):
            crossings.append(t)
        last = p.twist
    period = 2 * (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    expected = 2 * math.pi / math.sqrt(ks * (jm + jl) / (jm * jl))
    assert period == pytest.approx(expected, rel=2e-3)


@pytest.mark.parametrize("model", MODELS)
def test_energy_is_conserved_without_damping(model):
    p = plant(model, cs=0.0)
    p.omega_m, p.omega_l = 3.0, -1.0  # crosses the gap back and forth
    e0 = p.energy()
    worst = 0.0
    for _ in range(int(2.0 / H)):
        p.step(H, 0.0)
        worst = max(worst, abs(p.energy() / e0 - 1.0))
    assert len(p.contacts) >= 4
    assert worst < 5e-3


@pytest.mark.parametrize("model", MODELS)
def test_impact_torque_meets_the_bound_without_damping(model):
    ks, jm, jl, v = 3300.0, 0.4, 5.6, 2.0
    p = plant(model, ks=ks, jm=jm, jl=jl)
    p.omega_m = v  # mid-gap, closing at v
    peak_torque = peak_accel = 0.0
    for _ in range(int(0.2 / H)):
        p.step(H, 0.0)
        peak_torque = max(peak_torque, abs(p.shaft_torque))
        peak_accel = max(peak_accel, abs(p.load_accel))
    bound = v * math.sqrt(ks * jm * jl / (jm + jl))
    assert p.contacts[0][1] == pytest.approx(v, rel=1e-4)
    assert peak_torque == pytest.approx(bound, rel=5e-3)
    assert peak_accel <= bound / jl * 1.005


def test_elasto_backlash_has_no_damping_jump_and_loses_energy_in_contact():
    ks, jm, jl, v = 3300.0, 0.4, 5.6, 2.0
    p = plant("elasto_backlash", ks=ks, cs=30.0, jm=jm, jl=jl)
    p.omega_m = v
    first = None
    while not p.contacts or p.shaft.in_contact:
        p.step(H, 0.0)
        if p.shaft.in_contact and first is None:
            first = p.shaft_torque
    assert first is not None and abs(first) < 1.0  # the contact torque starts at zero
    rebound = abs(p.omega_m - p.omega_l)
    assert 0.0 < rebound < 0.9 * v  # the damper took energy; the masses separate slower


def test_physical_model_tends_to_dead_zone_as_damping_vanishes():
    a, b = plant("dead_zone", cs=0.0), plant("physical", cs=1e-6)
    for p in (a, b):
        p.omega_m = 2.0
    for _ in range(int(0.5 / H)):
        a.step(H, 10.0)
        b.step(H, 10.0)
    assert b.theta_l == pytest.approx(a.theta_l, abs=1e-6)


def test_physical_model_never_pulls_but_dead_zone_damping_can():
    cs = 300.0
    for model, may_pull in (("physical", False), ("dead_zone", True)):
        p = plant(model, cs=cs)
        p.theta_m = p.alpha + 0.001  # just in contact on the positive side
        p.shaft.reset(p.twist)
        p.omega_m = -5.0  # separating fast
        p.step(H, 0.0)
        assert (p.shaft_torque < 0) == may_pull


def test_rod_crank_gravity_is_balanced_at_mid_stroke_and_under_balance_leaves_a_residual():
    from gateway.mechanics.gravity import GravityTorque

    full = GravityTorque(GravityConfig(weight_torque=441.0, balance=1.0))
    under = GravityTorque(GravityConfig(weight_torque=441.0, balance=0.7))
    assert full(0.0) == pytest.approx(0.0)
    assert full(0.15) == pytest.approx(441.0 * (math.cos(0.15) - 1.0))
    assert under(0.0) == pytest.approx(0.3 * 441.0)
    # the plant's load is the same formula
    p = plant(load=LoadConfig(gravity=GravityConfig(weight_torque=441.0, balance=0.7)))
    assert p.load(0.0, 0.1) == pytest.approx(under(0.1))


def test_balance_springs_push_and_never_pull():
    """Compression springs preloaded to carry the weight at mid stroke, falling by k per rad as
    the crank rises: below mid stroke they push more than the weight (the net torque lifts), above
    it less, and past the angle where the preload is spent they leave their seat and carry nothing."""
    from gateway.mechanics.gravity import GravityTorque

    w, k = 441.0, 1000.0
    g = GravityTorque(GravityConfig(weight_torque=w, balance=1.0, spring_rate=k))
    spent = w / k  # 0.441 rad above mid stroke
    assert g(-0.1) < 0.0 < g(0.1)  # restoring towards mid stroke from both sides
    assert g(0.2) == pytest.approx(w * math.cos(0.2) - (w - k * 0.2))
    for theta in (spent + 0.01, 1.0, 2.0):
        assert g(theta) == pytest.approx(w * math.cos(theta)), theta  # the weight alone
    assert g(-1.0) == pytest.approx(w * math.cos(-1.0) - (w + k))


def test_settle_puts_the_plant_at_rest_in_contact():
    p = plant(cl=1.0, load=LoadConfig(steps=(TorqueStep(torque=400.0),)))
    torque = p.settle(0.0, speed=10.0)
    assert torque == pytest.approx(410.0)
    for _ in range(int(0.1 / H)):
        p.step(H, torque)
    assert p.omega_m == pytest.approx(10.0, abs=1e-6)
    assert p.omega_l == pytest.approx(10.0, abs=1e-6)


def test_actuator_applies_dead_time_lag_and_saturation():
    import numpy as np

    from emulator import physics as ph

    act = TorqueActuator(delay=0.004, lag=0.006, peak_torque=100.0)
    act.command(0.0, 150.0)
    p = plant()
    h, out, rows = 1e-4, [], np.zeros((1, 2))
    for k in range(300):  # one sub-step at a time, as the drive's kernel runs them
        taken, _ = ph.advance(p.x, p.p, p.steps, p.sines, act.x, act.p, act.queue, act.waiting, True, False, k, 1, h,
                              act.decay(h), rows)
        act.taken(taken)
        out.append(((k + 1) * h, act.torque))
    assert all(tm == 0.0 for ts, tm in out if ts < 0.004 - 1e-9)
    after_one_tau = dict(out)[min(dict(out), key=lambda x: abs(x - 0.010))]
    assert after_one_tau == pytest.approx(100.0 * (1 - math.exp(-1)), rel=0.03)
    assert act.saturated and out[-1][1] <= 100.0


def test_disturbance_profiles_add_up():
    load = LoadTorque(LoadConfig(steps=(TorqueStep(torque=400.0, start=1.0, end=2.0),),
                                 sines=(TorqueSine(amplitude=50.0, frequency=2.0, start=0.5),)))
    assert load(0.4, 0.0) == 0.0
    assert load(0.625, 0.0) == pytest.approx(50.0)  # a quarter period after its start
    assert load(1.5, 0.0) == pytest.approx(400.0 + 50.0 * math.sin(2 * math.pi * 2.0 * 1.0), abs=1e-9)
    assert load(2.5, 0.0) == pytest.approx(0.0, abs=1e-9)


def test_the_contact_record_is_bounded_for_an_emulator_that_runs_for_days():
    from collections import deque

    from emulator.plant import TwoMassPlant
    from gateway.config import load_preset

    ax = load_preset("motion-base-3dof").axes["front"]
    p = TwoMassPlant(ax.plant, ax.load)
    assert isinstance(p.contacts, deque) and p.contacts.maxlen == TwoMassPlant.MAX_CONTACTS


# ----------------------------------------------------------------- brake and end stops
def braked_plant(holding=500.0, stops=(None, None), play=0.1):
    from gateway.config.schema import BrakeConfig, EndStopConfig

    cfg = PlantConfig(motor_inertia=0.4, load_inertia=5.6, shaft=ShaftConfig(model="physical", stiffness=3300.0,
                                                                               backlash=play),
                      brake=BrakeConfig(holding_torque=holding),
                      end_stops=EndStopConfig(min=stops[0], max=stops[1], stiffness=1e6, damping=0.0))
    return TwoMassPlant(cfg, LoadConfig())


def test_the_brake_holds_below_its_torque_and_slips_above_it_at_the_closed_form_rate():
    p = braked_plant()
    for _ in range(int(0.5 / H)):
        p.step(H, 300.0, brake_on=True)  # less than the holding torque; the motor is in the gap
    assert p.omega_m == 0.0 and p.theta_m == 0.0 and p.braked
    q = braked_plant()
    t = 0.02  # stays inside the gap: 100 N·m over 0.4 kg·m² moves 50 mrad in 20 ms
    for _ in range(round(t / H)):
        q.step(H, 600.0, brake_on=True)
    assert q.omega_m == pytest.approx((600.0 - 500.0) / 0.4 * t, rel=1e-3)
    assert not q.braked and q.brake_torque == pytest.approx(-500.0)


def test_the_brake_stops_a_spinning_motor_in_the_closed_form_time_and_then_holds():
    p = braked_plant(play=10.0)  # a wide gap: the motor alone
    p.omega_m = 2.0
    t, stopped = 0.0, None
    while t < 0.01:
        p.step(H, 0.0, brake_on=True)
        t += H
        if stopped is None and p.braked:
            stopped = t
    assert stopped == pytest.approx(2.0 * 0.4 / 500.0, abs=2 * H)  # ω0·Jm / H
    assert p.omega_m == 0.0
    assert p.theta_m == pytest.approx(0.5 * 2.0 * (2.0 * 0.4 / 500.0), rel=0.02)  # ω0·t/2


def test_an_end_stop_throws_the_load_back_at_its_impact_speed_with_the_contact_s_peak_torque():
    p = braked_plant(holding=0.0, stops=(-0.1, 0.1), play=10.0)  # the load alone, no damping
    p.theta_l, p.omega_l = 0.05, 1.0
    peak = 0.0
    for _ in range(int(0.2 / H)):
        p.step(H, 0.0)
        peak = max(peak, p.stop_torque)
    assert p.impacts == 1 and p.impact_speed == pytest.approx(1.0, rel=1e-3)
    assert p.omega_l == pytest.approx(-1.0, rel=1e-2)  # elastic: back at the same speed
    assert peak == pytest.approx(1.0 * math.sqrt(1e6 * 5.6), rel=1e-2)  # v·√(k·J)
    assert p.theta_l < 0.1


@pytest.mark.parametrize("rate_step, faithful", [(0.5, True), (2.5, False)])
def test_the_step_bound_the_config_enforces_is_where_the_physics_stays_faithful(rate_step, faithful):
    """An elastic end-stop impact at the bound (stop rate · step = MAX_RATE_STEP) throws the load
    back within 2 % of its speed; well beyond the stability limit of 2 the step diverges. That
    bound is what `config check` refuses beyond (gateway.mechanics.modes)."""
    from gateway.mechanics.modes import MAX_RATE_STEP, fastest_mode

    p = braked_plant(holding=0.0, stops=(-0.1, 0.1), play=10.0)
    what, rate, _ = fastest_mode(p.cfg)
    assert what == "the end stops' stiffness"
    h = rate_step / rate
    p.theta_l, p.omega_l = 0.05, 1.0
    with np.errstate(all="ignore"):
        for _ in range(int(0.2 / h)):
            p.step(h, 0.0)
    back = math.isfinite(p.omega_l) and p.omega_l == pytest.approx(-1.0, rel=0.02)
    assert back == faithful and (rate_step <= MAX_RATE_STEP) == faithful


def _free_motor_speed_after(references, delay, h=1e-4, steps=10, lag=0.0):
    """The motor alone in a wide gap, no friction: the speed after `steps` sub-steps of h, driven
    by an actuator (lag te) that got these (arrival time, torque) references."""
    from emulator import physics as ph

    act = TorqueActuator(delay=delay, lag=lag, peak_torque=1000.0)
    for t, torque in references:
        act.command(t, torque)
    p = plant("dead_zone", play=10.0)
    taken, _ = ph.advance(p.x, p.p, p.steps, p.sines, act.x, act.p, act.queue, act.waiting, True, False, 0, steps, h,
                          act.decay(h), np.zeros((4, 2)))
    assert taken == len(references) and p.t == pytest.approx(steps * h)
    return p.omega_m


def test_a_torque_reference_acts_from_its_exact_time_even_within_a_step():
    """Effect times off the grid (2.5 and 2.7 sub-steps): each torque acts from its own time, so
    the speed is the closed form ∫T/Jm dt, not the one of a reference moved to a step's start."""
    jm, end = 0.4, 10 * 1e-4
    assert _free_motor_speed_after([(0.0, 100.0)], delay=2.5e-4) == pytest.approx(100.0 / jm * (end - 2.5e-4),
                                                                                  rel=1e-9)
    both = _free_motor_speed_after([(0.0, 100.0), (0.2e-4, -100.0)], delay=2.5e-4)  # two in one step
    assert both == pytest.approx((100.0 * 0.2e-4 - 100.0 * (end - 2.7e-4)) / jm, rel=1e-9)


def test_the_lag_s_torque_impulse_is_exact_on_a_coarse_grid():
    """Through the first-order lag the motor's speed is the closed form
    T/Jm·(t − t0 − te·(1 − e^(−(t − t0)/te))) at every step, however coarse the grid (0.4 te)."""
    jm, te, t0 = 0.4, 1e-3, 2.5e-4
    for steps in (3, 5, 10, 30):
        t = steps * 4e-4
        want = 100.0 / jm * (t - t0 - te * (1 - math.exp(-(t - t0) / te)))
        assert _free_motor_speed_after([(0.0, 100.0)], delay=t0, h=4e-4, steps=steps, lag=te) == pytest.approx(
            want, rel=1e-9)


def test_the_encoders_read_the_angles_at_the_frame_s_time_between_grid_points(default_cfg):
    from emulator.drive import DriveModel

    d = DriveModel("front", default_cfg.axes["front"])
    h = 1e-4
    d.advance(0, 1, h)
    p = d.plant
    p.theta_m, p.theta_l, p.omega_m, p.omega_l = 0.0, 0.0, 2.0, 2.0
    motor, load = d.feedback(p.t + 0.6 * h)
    assert motor.position == pytest.approx(2.0 * 0.6 * h, abs=2 * d.motor_encoder.q)
    assert load.position == pytest.approx(2.0 * 0.6 * h, abs=2 * d.load_encoder.q)
    motor, _ = d.feedback(p.t + 5 * h)  # never carried further than one step
    assert motor.position == pytest.approx(2.0 * h, abs=2 * d.motor_encoder.q)


def test_the_default_machine_s_grid_counts_the_bounces_a_finer_grid_counts(default_cfg):
    """Whether a gear rebounds off its flank or stays on it turns on the integration step: on the
    default machine's own grid, PID's contacts over a run (the bench's closing-speed and contact
    figures come from them) are those of a grid four times finer (docs/algorithms.md §1,
    "Integration"; a 10 kHz grid counted 40 against 35 here)."""
    import dataclasses

    from gateway.bench.simulate import simulate
    from gateway.bench.variants import only_axis, with_controller

    one = with_controller(only_axis(default_cfg, "front"), default_cfg.controllers["pid"])
    counts = []
    for factor in (1, 4):
        trace = simulate(dataclasses.replace(one, physics_hz=one.physics_hz * factor), 10.0)["front"]
        counts.append([t for t, _ in trace.contacts if t >= 2.0])
    grid, finer = counts
    assert len(grid) > 20  # the run crosses the play
    assert len(grid) == len(finer)
    assert max(abs(a - b) for a, b in zip(grid, finer)) < 2e-3  # the same contacts, within a cycle


def test_physics_stepped_on_demand_answers_as_physics_stepped_at_every_call(default_cfg, monkeypatch):
    """The emulator steps its physics where it is needed (a SYNC's sample, a drive's change of
    state, a tick with the physics a cycle behind), not at every COMMAND and tick: a session from
    an unbalanced rest on the brakes through enabling, motion, one drive's commands lost while SYNC
    flows (its command watchdog trips between two SYNCs), and the gateway's silence answers with
    the frames, bit for bit, and ends in the state, that stepping at every call gives."""
    from emulator.core import EmulatorCore
    from harness import Machine

    def session():
        m = Machine(default_cfg, gateway_silent_after=1.2, faults=["loss:p=1,dir=in,axis=rear_left@0.7"])
        for d in m.emulator.drives.values():
            d.plant.settle(0.08)  # off the springs' balance: the brakes hold a torque until enabling
        m.gateway.enable(0.0)
        m.run(1.4)
        frames = [(t, f.arbitration_id, bytes(f.data)) for t, sender, f in m.frames if sender == 1]
        return frames, [(d.state, d.brake_on, d.plant.theta_l, d.plant.omega_m) for d in m.emulator.drives.values()]

    on_demand = session()
    monkeypatch.setattr(EmulatorCore, "_only_queues", lambda self, msg: False)
    monkeypatch.setattr(EmulatorCore, "_tick_needs_physics", lambda self, t: True)
    every_call = session()
    assert len(on_demand[0]) > 1000
    assert on_demand == every_call
