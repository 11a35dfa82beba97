"""The compensators: discretisation, estimates, limits, and the TU/e report's claims on the bench."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gateway.bench.motions import RoundedSource
from gateway.bench.simulate import simulate
from gateway.bench.variants import only_axis, with_controller
from gateway.config import ConfigError, load_preset, parse_config
from gateway.control import AxisFeedback, Reference, make_controller
from gateway.control.filters import DiscreteFilter, biquad, frequency_response, tustin
from gateway.control.linuxcnc import LinuxCncBacklash
from gateway.control.soft_switching import switching_weight
from gateway.control.speed_filter import SpeedFilter
from gateway.motion.cue import MotionCue


def _continuous_g(c, w):
    s = 1j * w
    g = c.kp * (c.ti * s + 1) / (c.ti * s)
    om, z = c.omega, c.zeta
    for a, b in ((0, 1), (2, 3)):
        g *= (s ** 2 / om[a] ** 2 + 2 * z[a] * s / om[a] + 1) / (s ** 2 / om[b] ** 2 + 2 * z[b] * s / om[b] + 1)
    return g


@pytest.mark.parametrize("name", ["g_high", "g_low"])
def test_tustin_speed_controller_matches_the_continuous_frequency_response(name):
    """The discrete G(z), measured by driving the controller object with sines, against G(jω) of
    eq. 2.9 up to a fifth of the Nyquist frequency (Tustin's warping stays below a few %)."""
    cfg = load_preset("tue-dct-2006")
    c = cfg.controllers[name]
    dt = 1.0 / cfg.cycle_hz
    for w in (5.0, 20.0, 45.0, 80.0, 150.0, 300.0, 600.0):
        ctrl = SpeedFilter(c, dt)
        ctrl.reset(0.0)
        n = int(round(40 * 2 * math.pi / w / dt))
        t = np.arange(n) * dt
        e = np.sin(w * t)
        u = np.array([ctrl.output(x, dt) for x in e])
        half = slice(n // 2, n)
        basis = np.column_stack([np.sin(w * t[half]), np.cos(w * t[half]), np.ones(n - n // 2), t[half]])
        coef = np.linalg.lstsq(basis, u[half], rcond=None)[0]
        measured = coef[0] + 1j * coef[1]  # u = Re(G·e^{jωt}) for e = sin: a·sin + b·cos ↔ a + jb
        g = _continuous_g(c, w)
        assert abs(measured - g) / abs(g) < 0.05, (name, w, measured, g)


def test_tustin_coefficients_against_the_bilinear_map():
    b, a = tustin([1.0], [0.01, 1.0], 0.001)  # 1/(0.01 s + 1) at 1 kHz
    assert a[0] == 1.0
    w = np.array([1.0, 10.0, 100.0])
    h = frequency_response(b, a, w, 0.001)
    wd = 2 / 0.001 * np.tan(w * 0.001 / 2)  # the frequency Tustin maps ω to
    assert np.allclose(h, 1 / (0.01j * wd + 1), rtol=1e-9)


def test_filters_start_in_steady_state():
    f = biquad(80, 0.25, 80, 0.55, 0.001)
    f.reset(3.0)
    assert all(abs(f.step(3.0) - 3.0) < 1e-9 for _ in range(50))
    lag = DiscreteFilter.from_continuous([1.0], [0.01, 1.0], 0.001)
    lag.reset(-2.0)
    assert lag.step(-2.0) == pytest.approx(-2.0)


@pytest.mark.parametrize("den", [[1.0], [0.01, 1.0], [1e-4, 0.02, 1.0], [1e-6, 3e-4, 0.03, 1.0]])
def test_each_filter_order_steps_as_the_general_form(den):
    """The orders the controllers run are unrolled: bit for bit the general form's arithmetic."""
    num = [0.5 * (k + 1) for k in range(len(den))]
    fast = DiscreteFilter.from_continuous(num, den, 0.002)
    general = DiscreteFilter.from_continuous(num, den, 0.002)
    fast.reset(0.3)
    general.reset(0.3)
    xs = [math.sin(0.37 * k) + 0.1 * (k % 7) for k in range(200)]
    assert [fast.step(x) for x in xs] == [general._step_any(x) for x in xs]
    assert fast.state == general.state


def test_switching_weight_is_eq_3_1():
    assert switching_weight(0.0, 0.0, 165.0) == 0.0
    assert switching_weight(-82.5, 0.0, 165.0) == pytest.approx(0.5)
    assert switching_weight(400.0, 0.0, 165.0) == 1.0
    assert switching_weight(50.0, 100.0, 300.0) == 0.0


def test_linuxcnc_offset_ramp_respects_its_velocity_and_acceleration_limits():
    cfg = load_preset("motion-base-3dof")
    c = cfg.controllers["linuxcnc"]
    comp = LinuxCncBacklash(c)
    comp.reset(0.0)
    dt = 0.002
    offsets, rates = [], []
    for k in range(400):
        v = 0.1 if (k // 100) % 2 == 0 else -0.1  # reversals every 0.2 s
        ref, _ = comp.shape(Reference(0.0, v, 0.0), AxisFeedback(0.0, 0.0, None, 0.0), dt)
        offsets.append(comp.offset)
        rates.append(comp.offset_rate)
    assert max(abs(r) for r in rates) <= c.max_velocity + 1e-12
    assert max(abs(b - a) for a, b in zip(rates, rates[1:])) <= c.max_acceleration * dt + 1e-12
    tol = c.max_acceleration * dt * dt  # a discrete ramp may pass its target by less than one step's braking
    assert max(offsets) == pytest.approx(c.play / 2, abs=tol) and min(offsets) == pytest.approx(-c.play / 2, abs=tol)
    assert offsets[-1] == pytest.approx(-c.play / 2)  # and settles on it


def test_linuxcnc_play_table_is_interpolated_by_position():
    cfg = load_preset("motion-base-3dof")
    c = dataclasses.replace(cfg.controllers["linuxcnc"], table=(
        dataclasses.replace(_point(), position=-0.1, play=0.002), dataclasses.replace(_point(), position=0.1, play=0.006)))
    comp = LinuxCncBacklash(c)
    assert comp.play_at(0.0) == pytest.approx(0.004)
    assert comp.play_at(-1.0) == pytest.approx(0.002) and comp.play_at(1.0) == pytest.approx(0.006)


def _point():
    from gateway.config.schema import PlayTablePoint
    return PlayTablePoint(position=0.0, play=0.0)


def test_every_configured_controller_builds_and_runs_bounded_in_lock_step():
    cfg = only_axis(load_preset("motion-base-3dof"), "front")
    lim = cfg.axes["front"].limits
    for name in cfg.controllers:
        tr = simulate(with_controller(cfg, name), 3.0)["front"]
        assert np.all(np.abs(tr["command"]) <= lim.max_torque + 1e-9), name
        slew = np.abs(np.diff(tr["command"])) * cfg.cycle_hz
        assert np.all(slew <= lim.max_slew * 1.0001), name
        assert np.max(np.abs(tr["theta_l"] - tr["ref_position"])) < 0.01, name  # tracks, to a few mrad


def test_adaptive_inverse_learns_an_unknown_play_from_the_load_encoder():
    from gateway.bench.scenarios.ensica import with_sensor
    from gateway.bench.variants import with_shaft

    base = only_axis(load_preset("motion-base-3dof"), "front")
    true = 2.0 * base.axes["front"].plant.shaft.backlash
    cfg = with_shaft(base, backlash=true)
    c = with_sensor(cfg.controllers["torque_inverse"], "load")
    tr = simulate(with_controller(cfg, c), 6.0)["front"]
    est = tr["play_plus"] - tr["play_minus"]
    assert est[0] == pytest.approx(true / 2, rel=0.05)  # starts at the configured (nominal) play
    assert abs(est[-1] - true) < abs(est[0] - true) * 0.5  # and moves most of the way to the truth
    assert np.all(tr["play_plus"] >= 0) and np.all(tr["play_minus"] <= 0)  # projection


def test_named_controllers_resolve_and_bad_references_are_config_errors():
    doc = _tiny()
    doc["controllers"] = {"slow": {"type": "pi_speed", "kp": 10.0, "ti": 0.2}}
    doc["axis"]["a"]["controller"] = "slow"
    doc["axis"]["a"]["cue"] = {"kind": "speed"}
    cfg = parse_config(doc)
    assert cfg.axes["a"].controller.kp == 10.0
    doc["axis"]["a"]["controller"] = "fast"
    with pytest.raises(ConfigError, match="no \\[controllers.fast\\]"):
        parse_config(doc)
    doc["axis"]["a"]["controller"] = {"type": "speed_filter", "kp": 1.0, "ti": 0.2, "omega": [1.0, 2.0], "zeta": [0.1, 0.2]}
    with pytest.raises(ConfigError, match="expected 4 numbers"):
        parse_config(doc)


def test_a_load_sensor_without_a_load_encoder_is_refused():
    cfg = load_preset("motion-base-3dof")
    c = cfg.controllers["torque_inverse"]
    doc = _tiny()
    doc["axis"]["a"]["controller"] = _as_table(dataclasses.replace(
        c, adaptation=dataclasses.replace(c.adaptation, sensor="load")))
    with pytest.raises(ConfigError, match="adaptation.sensor"):
        parse_config(doc)


def _as_table(obj):
    if dataclasses.is_dataclass(obj):
        return {f.name: _as_table(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if getattr(obj, f.name) is not None}
    if isinstance(obj, tuple):
        return [_as_table(v) for v in obj]
    return obj


def _tiny() -> dict:
    return {"name": "tiny", "axis": {"a": {
        "node": 1,
        "plant": {"motor_inertia": 1.0, "load_inertia": 1.0, "shaft": {"stiffness": 1000.0, "backlash": 0.01}},
        "drive": {"rated_torque": 100.0, "peak_torque": 200.0},
        "controller": {"type": "pid", "kp": 100.0},
        "limits": {"max_torque": 100.0, "max_slew": 10000.0},
    }}}


def test_factory_builds_every_type_in_the_presets():
    for preset in ("motion-base-3dof", "tue-dct-2006"):
        cfg = load_preset(preset)
        ax = next(iter(cfg.axes.values()))
        for c in cfg.controllers.values():
            ctrl = make_controller(dataclasses.replace(ax, controller=c), 1.0 / cfg.cycle_hz)
            ctrl.reset(10.0)
            u = ctrl.step(Reference(0.0, 0.0, 0.0), AxisFeedback(0.0, 0.0, 0.0, 10.0), 1.0 / cfg.cycle_hz)
            assert math.isfinite(u)


@pytest.mark.parametrize("load, applied, offset", [(800.0, False, 200.0), (-800.0, False, -200.0),
                                                   (200.0, True, 200.0), (-100.0, True, -400.0)])
def test_soft_switching_with_one_shared_integral_settles_where_separate_integrals_limit_cycle(load, applied, offset):
    """The TU/e rig at 10 rad/s, the tuned blend (100/300 N·m), a load step and a controller started
    off its steady state: with the report's separate integrals the idle one's offset takes the
    loop into G_high's limit cycle; with one shared integral nothing is left free and it settles."""
    from gateway.bench.scenarios.soft_switching_map import SETTLED, run_case

    assert run_case(("soft_switching", "shared", load, applied, offset)) < SETTLED
    assert run_case(("soft_switching", "separate", load, applied, offset)) > 10 * SETTLED


@pytest.mark.parametrize("bandwidth", [0.0, 80.0])
def test_the_offset_ramp_lands_on_a_step_within_its_limits(bandwidth):
    from gateway.control.ramp import RampFollower

    r, dt = RampFollower(0.0, bandwidth=bandwidth), 0.002
    vmax, amax = 0.2, 0.75
    positions = []
    for _ in range(1000):
        before = r.velocity
        r.step(0.004, vmax, amax, dt)
        assert abs(r.velocity) <= vmax + 1e-12
        assert abs(r.velocity - before) <= amax * dt * (1 + 1e-9)
        positions.append(r.position)
    assert max(positions) <= 0.004 * 1.01  # overshoot under 1 % (critically damped, limits permitting)
    assert positions[-1] == pytest.approx(0.004, rel=1e-4)


def test_a_jittering_target_does_not_switch_the_offset_ramps_acceleration():
    """A target jittering by ±5 µrad (a quantised reference): braking at full acceleration switches
    ±max every cycle; the linear zone answers with a small fraction of it."""
    from gateway.control.ramp import RampFollower

    rng = np.random.default_rng(0)
    amax, dt = 0.75, 0.002
    rms = {}
    for bandwidth in (0.0, 80.0):
        r = RampFollower(0.0, bandwidth=bandwidth)
        acc = []
        for i in range(3000):
            r.step(1e-3 + rng.uniform(-5e-6, 5e-6), 0.2, amax, dt)
            if i > 1000:
                acc.append(r.acceleration)
        rms[bandwidth] = float(np.sqrt(np.mean(np.square(acc))))
    assert rms[0.0] > 0.3 * amax  # the time-optimal follower hunts
    assert rms[80.0] < 0.1 * amax


def test_the_ramp_follows_a_smooth_moving_target_with_its_acceleration_fed_forward():
    """With a linear zone and the target's velocity and acceleration given, a sine within the limits
    is followed within a few µrad and with its own acceleration (fed back alone, the error would be
    a/ω², 1.1 mrad here), without chatter."""
    from gateway.control.ramp import RampFollower

    r, dt, w = RampFollower(0.0, bandwidth=30.0), 0.002, 2.0 * np.pi * 0.5
    errors, accel_errors, accel = [], [], []
    for i in range(1, 3000):
        t = i * dt
        x, v, a = 0.1 * np.sin(w * t), 0.1 * w * np.cos(w * t), -0.1 * w * w * np.sin(w * t)
        r.step(x, 1.0, 3.0, dt, v, a)
        if t > 1.0:
            errors.append(x - r.position)
            accel_errors.append(a - r.acceleration)
            accel.append(r.acceleration)
    assert np.max(np.abs(errors)) < 1e-5
    assert np.max(np.abs(accel_errors)) < 0.02 * 0.1 * w * w
    assert np.max(np.abs(np.diff(accel))) < 0.01 * 0.1 * w * w  # smooth: no switching


def test_a_quantised_reference_moves_the_torque_inverse_s_torque_less_and_the_rate_filter_smooths_what_is_left():
    """The anticipation multiplies the predicted torque's rate, a difference of the reference's.
    Rounded to 1e-3 rad/s near a reversal, the velocity steps the load's Coulomb term
    (tanh(v / 5 mrad/s)) by a fifth of it a cycle; taken into the rate, that put 4.5 times the
    clean cue's cycle-to-cycle torque change on the drive. The Coulomb term is now placed ahead from
    the velocity, not extrapolated, so what is left is the acceleration's quantum in the inertia
    term: about twice the clean figure unfiltered (under 3 times), and the rate filter (20 ms)
    takes it back near the clean one (under 0.6 of the unfiltered)."""
    cfg = only_axis(load_preset("motion-base-3dof"), "front")
    ti = cfg.controllers["torque_inverse"]
    rounded = RoundedSource(MotionCue(cfg), (1e-5, 1e-3, 1e-2))  # speed to 1e-3 rad/s, acceleration to 0.01
    chatter = {}
    for label, tau, motion in (("clean", 0.0, None), ("rounded", 0.0, rounded), ("filtered", 0.02, rounded)):
        machine = with_controller(cfg, dataclasses.replace(ti, rate_filter_time=tau))
        tr = simulate(machine, 6.0, motion=motion)["front"]
        chatter[label] = float(np.sqrt(np.mean(np.diff(tr["command"][tr["t"] > 2.0]) ** 2)))
    assert chatter["rounded"] < 3.0 * chatter["clean"], chatter
    assert chatter["filtered"] < 0.6 * chatter["rounded"], chatter


@pytest.mark.parametrize("phase", [0.0007, 0.0013])
def test_the_load_s_coulomb_step_at_a_velocity_reversal_does_not_flip_the_torque_inverse_s_flank(phase):
    """Where the reference's velocity reverses, the load's Coulomb friction steps by 2·F̂l within a
    few cycles. Taken as a rate and extrapolated by the anticipation, that step read as a torque
    reversal 30 to 50 N·m ahead, and the hysteresis then held the other flank for 0.2 s: on a cabin
    10 kg lighter than its springs were set for, the inverse crossed the play twice where the
    shaft torque never left its side, and gave 4.4 times PID's seat shock. The step is placed at
    its own time ahead instead. Here the weight the springs miss (−31 N·m) keeps the predicted
    torque below −4.5 N·m through a 0.9 Hz sine's reversals: the gear stays on its flank."""
    from gateway.bench.scenarios.ensica import balanced_axis
    from gateway.control.torque_inverse import TorqueInverse

    cfg = balanced_axis()
    dt = 1.0 / cfg.cycle_hz
    ti = TorqueInverse(dataclasses.replace(cfg.controllers["torque_inverse"], static_torque_time=0.0), dt,
                       has_load_encoder=True)
    ti.static.value = -31.0
    amplitude, w = 0.05, 2 * math.pi * 0.9
    torque, flanks = [], []
    for i in range(int(6.0 / dt)):
        t = i * dt + phase
        r = Reference(-amplitude * math.cos(w * t), amplitude * w * math.sin(w * t),
                      amplitude * w * w * math.cos(w * t))
        torque.append(ti.predicted_shaft_torque(r))
        ti.step(r, AxisFeedback(motor_position=r.position, motor_velocity=r.velocity, load_position=r.position,
                                last_torque=0.0), dt)
        flanks.append(ti._side)
    assert max(torque) < -4.5
    settled = flanks[int(1.0 / dt):]
    assert set(settled) == {-1}, f"{sum(1 for a, b in zip(settled, settled[1:]) if a != b)} flank changes"
