"""The service's Prometheus endpoint, scraped while the service runs in its own process: the
machine state, each axis' state, tracking error and torque, frames, lateness and latency
histograms and datagrams by fate, under their documented names; and the fault counter's labels
without numbers."""

from __future__ import annotations

import urllib.request

import pytest

from prometheus_client.parser import text_string_to_metric_families

from click.testing import CliRunner

from gateway.cli import main
from gateway.monitoring.metrics import reason_kind
from tests.test_input_security import Sender, control, service, wait_for


LATENESS_HISTOGRAM = "lashgate_cycle_lateness_seconds"  # a histogram: value() reads its _count


def scrape(port: int) -> dict:
    text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5).read().decode()
    return {f.name: f for f in text_string_to_metric_families(text)}


def value(families: dict, name: str, **labels) -> float:
    fam = families[name]
    for s in fam.samples:
        if all(s.labels.get(k) == v for k, v in labels.items()) and s.name in (name, name + "_total", name + "_count"):
            return s.value
    raise KeyError((name, labels))


def test_the_metrics_endpoint_tells_the_running_machine(tmp_path):
    port, metrics = 47031, 47032
    proc = service(tmp_path, port, f"[metrics]\nport = {metrics}\nperiod = 0.05\n")
    sock = tmp_path / "s.sock"
    pc = Sender("127.0.0.1", port, 0.02)
    intruder = Sender("127.0.0.2", port, 0.1)
    try:
        pc.start()
        intruder.start()
        wait_for(sock, lambda d: d["state"] == "parked")
        assert control(sock, "arm")["ok"]
        wait_for(sock, lambda d: d["state"] == "running" and abs(d["axes"]["front"]["reference"] - 0.02) < 0.002)
        import time
        time.sleep(0.3)
        m = scrape(metrics)
        timing = control(sock, "status")["timing"]  # the built-in emulator: simulated time, nothing to time
        human = CliRunner().invoke(main, ["status", "--status-socket", str(sock)]).output
    finally:
        pc.stop()
        intruder.stop()
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert timing["simulated"] and timing["latency_p99_s"] is None and timing["after_sync_work_p99_s"] is None
    assert "frame in to out not measured" in human and "frame in to out p50" not in human
    assert value(m, "lashgate_machine_state", state="running") == 1.0
    assert value(m, "lashgate_machine_state", state="parked") == 0.0
    for axis in ("front", "rear_left", "rear_right"):
        assert value(m, "lashgate_axis_state", axis=axis, state="enabled") == 1.0
        assert abs(value(m, "lashgate_axis_tracking_error_radians", axis=axis)) < 0.01
        assert value(m, "lashgate_axis_feedback", axis=axis) > 100
    assert "lashgate_axis_torque_newton_metres" in m and "lashgate_axis_faults" in m
    assert 0.0 <= value(m, "lashgate_axis_compensation_ratio", axis="front") <= 1.0
    assert value(m, "lashgate_frames", direction="received") > 1000
    cycles, observations = value(m, "lashgate_cycles"), value(m, LATENESS_HISTOGRAM)
    assert cycles > 100 and abs(observations - cycles) <= 1  # the histogram holds one observation a cycle
    assert value(m, "lashgate_input_datagrams", fate="accepted") > 10
    assert value(m, "lashgate_input_datagrams", fate="not_allowed") > 10
    # the sender's 0.02 s, as the stream's clock finds it; a busy host delays the sender's thread and
    # bunches its datagrams (once 0.014998 s, beside two busy processes), so the check is a period in
    # seconds, within a factor of two, not a rate or milliseconds
    period = value(m, "lashgate_input_period_seconds")
    assert 0.01 < period < 0.04
    assert value(m, "lashgate_input_latency_seconds") == pytest.approx(2.25 * period, rel=1e-9)
    assert "rebuilt by b-spline" in human


def test_a_fault_reason_is_counted_by_its_kind_not_its_numbers():
    assert reason_kind("feedback silent for 0.021 s (limit 0.02 s)") == reason_kind("feedback silent for 0.035 s")
    assert reason_kind("EMCY 0x8130 on node 1") != reason_kind("feedback silent for 0.021 s")
