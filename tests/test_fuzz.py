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
