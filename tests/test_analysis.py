"""Describing-function analysis (docs/algorithms.md §5) and its check against the emulator."""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from gateway.analysis.limit_cycles import dead_zone_gain
from gateway.cli import main


def test_dead_zone_describing_function():
    assert dead_zone_gain(0.04, 0.05, 3300.0) == 0.0
    assert dead_zone_gain(1e6, 0.05, 3300.0) == pytest.approx(3300.0, rel=1e-6)
    # A = 2α: 1 − (2/π)(π/6 + √3/4)
    assert dead_zone_gain(0.1, 0.05, 1.0) == pytest.approx(1 - 2 / math.pi * (math.pi / 6 + math.sqrt(3) / 4))


def test_g_high_cycle_is_predicted_within_10_percent_frequency_and_20_percent_amplitude():
    r = CliRunner().invoke(main, ["analyze", "limit-cycles", "-c", "tue-dct-2006", "--controller", "g_high",
                                  "--verify", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    (cycle,) = doc["intersections"]
    sim = doc["simulated"]
    assert cycle["stable"] and sim["cycle"]
    assert abs(cycle["hz"] - sim["hz"]) / sim["hz"] < 0.10
    assert abs(cycle["amplitude"] - sim["amplitude"]) / sim["amplitude"] < 0.20
    assert set(cycle) == {"omega", "hz", "amplitude", "stable"}


def test_g_low_has_no_predicted_and_no_simulated_cycle():
    r = CliRunner().invoke(main, ["analyze", "limit-cycles", "-c", "tue-dct-2006", "--controller", "g_low",
                                  "--verify", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["intersections"] == [] and not doc["simulated"]["cycle"]
    text = CliRunner().invoke(main, ["analyze", "limit-cycles", "-c", "tue-dct-2006", "--controller", "g_low"])
    assert "none" in text.output


def test_analyze_refuses_what_it_cannot_analyse():
    runner = CliRunner()
    r = runner.invoke(main, ["analyze", "limit-cycles", "-c", "tue-dct-2006", "--controller", "soft_switching"])
    assert r.exit_code == 2 and "not linear time-invariant" in r.output
    r = runner.invoke(main, ["analyze", "limit-cycles", "-c", "tue-dct-2006", "--controller", "nope"])
    assert r.exit_code == 2 and "no [controllers.nope]" in r.output


def test_play_type_analysis_of_a_load_closed_position_loop():
    r = CliRunner().invoke(main, ["analyze", "limit-cycles", "--nonlinearity", "play", "--json"])
    assert r.exit_code == 0, r.output
    for i in json.loads(r.stdout)["intersections"]:
        assert i["amplitude"] > 4.3633e-3 / 2 and i["omega"] > 0
