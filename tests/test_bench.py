"""The lock-step bench: determinism, the twin, and the tue-models claim (TU/e report Fig. 3.1/3.2)."""

from __future__ import annotations

import json

from click.testing import CliRunner

from gateway.bench.metrics import oscillation, score
from gateway.bench.simulate import simulate, zero_play
from gateway.bench.variants import with_controller
from gateway.cli import main
from gateway.config import load_preset

import numpy as np


def test_two_identical_lock_step_runs_are_identical():
    cfg = load_preset("motion-base-3dof")
    a = simulate(cfg, 1.0)
    b = simulate(cfg, 1.0)
    for name in a:
        for ch in a[name].data:
            assert np.array_equal(a[name][ch], b[name][ch], equal_nan=True), (name, ch)
        assert json.dumps(score(a[name], None)) == json.dumps(score(b[name], None))


class _Talker:
    """Sends one numbered frame a tick; records what it receives."""

    def __init__(self):
        self.sent = 0
        self.got: list[int] = []

    def on_tick(self, t):
        import can
        self.sent += 1
        return [can.Message(arbitration_id=0x100, data=self.sent.to_bytes(4, "little"), is_extended_id=False)]

    def on_frame(self, frame, t):
        self.got.append(int.from_bytes(frame.data, "little"))
        return []


def test_the_link_jitter_delays_but_never_reorders_one_senders_frames():
    """A CAN bus is one wire: a jitter ten times the period delays frames, in their order."""
    from gateway.runners.lockstep import LinkModel, LockStep
    ls = LockStep(LinkModel(latency=1e-4, jitter=0.01, seed=3))
    a, b = _Talker(), _Talker()
    ls.add(a, 0.001)
    ls.add(b, 0.001, phase=0.0005)
    ls.run_until(0.5)
    assert len(b.got) > 450 and b.got == sorted(b.got) and len(set(b.got)) == len(b.got)


def test_the_twin_has_no_gap_and_the_backlash_plant_does():
    cfg = with_controller(load_preset("motion-base-3dof"), "pid")
    bl = simulate(cfg, 3.0)["front"]
    tw = simulate(zero_play(cfg), 3.0)["front"]
    m = score(bl, tw, start=0.5)
    assert score(tw, tw)["time_in_gap"] == 0.0
    assert m["time_in_gap"] > 0.1 and m["contacts"] > 0
    assert m["rms_error_ratio"] > 2.0  # PID alone cannot see the play on the load side
    assert m["shock_peak"] > 0.0


def test_oscillation_measures_a_known_sine():
    t = np.arange(0.0, 1.0, 1e-3)
    p2p, hz = oscillation(0.3 * np.sin(2 * np.pi * 7.0 * t) + 10.0, t)
    assert abs(p2p - 0.6) < 1e-3 and abs(hz - 7.0) < 0.5


def test_tue_models_agree_at_low_damping_and_disagree_at_high_damping_and_repeat_exactly():
    runner = CliRunner()
    first = runner.invoke(main, ["bench", "tue-models", "--json"])
    assert first.exit_code == 0, first.output
    second = runner.invoke(main, ["bench", "tue-models", "--json"])
    assert first.stdout == second.stdout  # deterministic to the last digit
    doc = json.loads(first.stdout)
    assert doc["scenario"] == "tue-models"
    assert {r["plant"] for r in doc["runs"]} == {"backlash", "twin"}
    for r in doc["runs"]:
        for key in ("rms_error", "peak_error", "rms_error_ratio", "osc_p2p", "osc_hz", "time_in_gap",
                    "closing_speed_max", "shock_peak", "torque_rms"):
            assert key in r["metrics"], key
    low, high = doc["model_comparison"]
    assert low["damping"] == "low" and high["damping"] == "high"
    assert low["relative_to_speed_excursion"] < 0.01
    assert high["relative_to_speed_excursion"] > 0.05
    assert doc["disagreement_ratio_high_to_low"] > 50


def test_bench_lists_scenarios_and_refuses_unknown_ones():
    runner = CliRunner()
    listed = runner.invoke(main, ["bench", "--list"])
    assert listed.exit_code == 0 and "tue-models" in listed.output
    unknown = runner.invoke(main, ["bench", "no-such"])
    assert unknown.exit_code == 2


def test_a_seed_is_refused_by_a_scenario_whose_motions_are_fixed():
    r = CliRunner().invoke(main, ["bench", "tue-models", "--seed", "1"])
    assert r.exit_code == 2 and "--seed is for library" in r.output, r.output


def test_bench_plot_of_a_position_scenario_is_a_png(tmp_path):
    out = tmp_path / "sine.png"
    r = CliRunner().invoke(main, ["bench", "tue-sine", "--plot", str(out)])
    assert r.exit_code == 0, r.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_scenario_that_learns_from_the_load_encoder_is_refused_on_a_profile_without_one():
    """--profile odrive takes the load encoder away: a scenario whose compensators learn from it
    is refused with the reason and exit 2 (before, a ValueError's traceback)."""
    result = CliRunner().invoke(main, ["bench", "friction-axis", "--profile", "odrive"])
    assert result.exit_code == 2, result.output
    assert "learns the play from the load encoder" in result.output and "native, cia402" in result.output
    assert "Traceback" not in result.output and not isinstance(result.exception, ValueError)


def test_a_run_records_what_a_plug_in_controller_holds_as_numpy_would_read_it():
    """The trace's probed channels take a controller's fields as they are: an int, a numpy float32,
    a bool, None (NaN), or nothing at all (NaN), each the float numpy's float arrays make of it."""
    from types import SimpleNamespace

    from gateway.bench.trace_rows import as_float, probe

    held = SimpleNamespace(motor_reference=SimpleNamespace(position=np.float32(0.1)), weight=1,
                           estimate=SimpleNamespace(plus=None, minus=True))
    got = [as_float(v) for v in probe(held)] + [as_float(v) for v in probe(SimpleNamespace())]
    expected = np.array(list(probe(held)) + list(probe(SimpleNamespace())), dtype=float)
    assert all(type(v) is float for v in got)
    np.testing.assert_array_equal(np.array(got), expected)
    assert np.isnan(got[2]) and got[0] == float(np.float32(0.1)) != 0.1
