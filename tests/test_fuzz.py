"""The fuzz run (tests/fuzz_cores.py) small and seeded: random frames onto the bus and random
datagrams into the input of the running, supervised default machine. The 100,000-frame run
is `python tests/fuzz_cores.py`; it prints its figures."""

from __future__ import annotations

import pytest

from fuzz_cores import fuzz


@pytest.mark.parametrize("hostile", [True, False], ids=["hostile", "refused"])
def test_fuzzed_cores_raise_nothing_stay_within_limits_and_count_every_bad_input(hostile):
    doc = fuzz(4000, 4000, seed=5, hostile=hostile)
    assert doc["gateway_frames_in"] == doc["expected_frames_in"]
    assert doc["counted_bad_or_foreign"] >= doc["bad_by_construction"] > 0
    assert doc["datagrams_counted"] == doc["datagrams_expected"]
    assert doc["max_torque_over_limit"] <= 1.0 and doc["commands_checked"] > 0
    assert doc["ok"], doc
    if not hostile:
        assert doc["final_state"] == "running" and doc["axis_faults"] == 0


@pytest.mark.parametrize("preset", ["motion-base-3dof", "motion-base-3dof-cia402", "motion-base-3dof-odrive"])
def test_a_fuzzed_configuration_is_refused_with_a_config_error_or_runs_within_its_limits(preset):
    """tests/fuzz_config.py small and seeded: one leaf of the preset changed at a time."""
    from fuzz_config import fuzz as fuzz_config

    doc = fuzz_config(150, seed=11, preset=preset, seconds=0.3)
    assert doc["refused"] > 0 and doc["ran"] > 0  # both paths were taken
    assert doc["ok"], "\n".join(doc["bugs"])
