"""How late the loop ran just before a fault: the service's status says it while the machine is in
fault, so that a host that could not keep the cycle is told from a drive's fault."""

from __future__ import annotations

import dataclasses
import threading

from click.testing import CliRunner

from gateway.cli import main
from gateway.config import load_preset
from gateway.runners.daemon import run_daemon
from gateway.runners.realtime import RunnerStats
from tests.test_input_security import control, wait_for

STALL = 0.4  # s the host holds the loop up once


def test_the_recent_lateness_is_kept_with_its_moment():
    st = RunnerStats()
    for k in range(100):
        st.record_lateness(k * 0.01, 0.05 if k == 30 else 0.001)
    assert st.lateness_max_between(0.2, 0.4) == 0.05
    assert st.lateness_max_between(0.31, 0.99) == 0.001
    assert st.lateness_max_between(2.0, 3.0) == 0.0  # nothing kept there
    assert len(st.lateness) == 100


def test_the_status_in_fault_tells_how_late_the_cycles_ran_in_the_second_before(tmp_path):
    """The built-in emulator, paced: the host stalls the loop once for STALL s; an axis faults
    0.2 s later (the status says the stall), and after a reset again 2.5 s after the stall (it
    does not, the stall is older than a second); before any fault the figure is None."""
    cfg = load_preset("motion-base-3dof")
    cfg = dataclasses.replace(cfg, bus=dataclasses.replace(cfg.bus, channel="fault-timing"),
                              input=dataclasses.replace(cfg.input, status_socket=str(tmp_path / "s.sock")))
    sock = tmp_path / "s.sock"
    stop = threading.Event()
    plan = {"stall_at": 0.5, "fault_at": 0.7}
    done = set()

    def host(t, core):
        if t >= plan["stall_at"] and "stall" not in done:
            done.add("stall")
            threading.Event().wait(STALL)
        if t >= plan["fault_at"] and "fault" not in done:
            done.add("fault")
            core.gateway.axes["front"].fault("a fault the test injected")

    job = threading.Thread(target=run_daemon, args=(cfg, 30.0),
                           kwargs=dict(with_emulator=True, status_socket=str(sock), stop=stop, progress=host))
    job.start()
    try:
        before = wait_for(sock, lambda d: d["time"] > 0.2)
        assert before["timing"]["lateness_before_fault_s"] is None
        first = wait_for(sock, lambda d: d["state"] == "fault")
        assert first["timing"]["lateness_before_fault_s"] >= 0.75 * STALL, first["timing"]
        human = CliRunner().invoke(main, ["status", "--status-socket", str(sock)]).output
        assert "in the second before the fault, cycles ran up to" in human, human
        assert control(sock, "reset")["ok"]
        parked = wait_for(sock, lambda d: d["state"] == "parked")
        assert parked["timing"]["lateness_before_fault_s"] is None  # out of fault: no figure
        plan["fault_at"] = max(parked["time"] + 0.2, plan["stall_at"] + 2.5)
        done.discard("fault")
        second = wait_for(sock, lambda d: d["state"] == "fault")
        assert second["timing"]["lateness_before_fault_s"] < 0.75 * STALL, second["timing"]
    finally:
        stop.set()
        job.join(60)
