"""The real-time set-up: what is asked is applied for the session and undone after it; what the
host refuses is reported in words and the run goes on; off by default."""

from __future__ import annotations

import dataclasses
import gc
import os

from gateway.config import load_preset
from gateway.config.schema import RealtimeConfig
from gateway.runners.rt_setup import realtime_setup

CFG = load_preset("motion-base-3dof")


def with_rt(**kw):
    return dataclasses.replace(CFG, realtime=RealtimeConfig(**kw))


def test_off_by_default_it_changes_nothing_and_says_what_kernel_it_is():
    before = (os.sched_getscheduler(0), os.sched_getaffinity(0), gc.isenabled())
    with realtime_setup(CFG) as (report, pacer):
        assert set(report) == {"kernel"} and pacer is None
        assert (os.sched_getscheduler(0), os.sched_getaffinity(0), gc.isenabled()) == before


def test_what_is_granted_holds_for_the_session_and_is_undone_after_it():
    before = (os.sched_getscheduler(0), os.sched_getaffinity(0))
    cpu = min(before[1])
    with realtime_setup(with_rt(priority=10, cpus=(cpu,), gc="quiet", gc_every=3)) as (report, pacer):
        if "refused" not in report["priority"]:
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
        assert os.sched_getaffinity(0) == {cpu} and report["cpus"] == str(cpu)
        assert not gc.isenabled() and pacer is not None
        for _ in range(3):
            pacer.after_cycle()
    assert (os.sched_getscheduler(0), os.sched_getaffinity(0)) == before
    assert gc.isenabled()


def test_what_the_host_refuses_is_reported_in_words_and_the_rest_goes_on():
    with realtime_setup(with_rt(cpus=(4095,), gc="quiet")) as (report, pacer):
        assert "refused" in report["cpus"] and "4095" in report["cpus"]
        assert pacer is not None and not gc.isenabled()
    assert gc.isenabled()
