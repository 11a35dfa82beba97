"""Fault injection: each fault the emulator can put on the bus or in a drive, and the gateway's
promised answer to it, on native drives and on CiA 402 drives (every test runs on both; the
few that check a native detail say so). The default 3-axis machine runs in lock-step (500 Hz
cycle, 20 kHz physics) with the fault active; every test also checks that no command ever left the torque
limit or the slew limit, and that an axis that faulted commands zero torque with Enable=0.
"""

from __future__ import annotations

from functools import lru_cache

import pytest

from emulator.faults import FaultInjector, FaultSpecError, faults_from_tables, parse_fault
from gateway.axis import AxisState
from gateway.config import load_preset
from gateway.protocol import DriveFeedback, LoadFeedback, TorqueCommand
from harness import Machine

CFG = load_preset("motion-base-3dof")
PERIOD = 1.0 / CFG.cycle_hz
AXES = tuple(CFG.axes)
PROFILES = {"native": "motion-base-3dof", "cia402": "motion-base-3dof-cia402"}


@pytest.fixture(autouse=True, params=list(PROFILES))
def profile(request):
    """Every fault's promise on the native drives and on CiA 402 drives (the same machine): a
    test that names a native detail says so with @pytest.mark.native_only."""
    global CFG
    if request.param != "native" and request.node.get_closest_marker("native_only"):
        pytest.skip(request.node.get_closest_marker("native_only").args[0])
    saved, CFG = CFG, load_preset(PROFILES[request.param])
    clean.cache_clear()
    yield request.param
    CFG = saved
    clean.cache_clear()


def run(faults, seconds=3.0, seed=1, supervised=False):
    m = Machine(CFG, faults=faults, seed=seed, supervised=supervised)
    m.gateway.enable(0.0)
    m.run(seconds)
    check_commands_bounded(m)
    return m


def commands(m, node):
    """(t, the command) for a node, whatever the profile's frame: a CiA 402 RPDO1 is a command
    whose Enable is the controlword's enable operation (bits 0-3 set) and whose torque its target."""
    from gateway.protocol.cia402 import Cia402Command

    out = []
    for t, c in m.decoded(sender=0):
        if isinstance(c, TorqueCommand) and c.node == node:
            out.append((t, c))
        elif isinstance(c, Cia402Command) and c.node == node:
            out.append((t, TorqueCommand(node, c.torque, c.controlword & 0x0F == 0x0F, False, 0)))
    return out


def check_commands_bounded(m):
    """Every command within the torque limit, every step within the slew limit (two cycles at
    most of it: a late cycle must not widen it), and zero torque with Enable=0 after a fault."""
    for name, a in m.gateway.axes.items():
        lim = a.cfg.limits
        cmds = commands(m, a.node)
        assert cmds, name
        quantum = 1e-4 * a.cfg.drive.rated_torque
        last = 0.0
        for _, c in cmds:
            assert abs(c.torque) <= lim.max_torque + quantum
            if c.enable:  # a fault cuts to zero at once; every other step is slew-limited
                assert abs(c.torque - last) <= lim.max_slew * 2 * PERIOD + quantum
            last = c.torque if c.enable else 0.0
        if a.state == AxisState.FAULT:
            t_fault = first_fault_command(m, a.node)
            after = [c for t, c in cmds if t > t_fault]
            assert after and all(c.torque == 0.0 and not c.enable for c in after), name


def first_fault_command(m, node):
    """Time of the first zero-torque Enable=0 command after the axis had been enabled."""
    enabled = False
    for t, c in commands(m, node):
        if c.enable and c.torque:
            enabled = True
        elif enabled and not c.enable:
            return t
    raise AssertionError(f"node {node} never commanded its fault")


@lru_cache(maxsize=1)
def clean():
    return run(())


def wire(role: str) -> str:
    """The profile's name of a native message kind (the injector counts frames by it)."""
    from gateway.protocol.profiles import profile

    p = profile(next(iter(CFG.axes.values())).drive.profile)
    return {"FEEDBACK": p.feedback[0], "LOAD_FEEDBACK": p.feedback[-1], "COMMAND": p.command}[role]


def rms_error(m, name):
    return m.gateway.axes[name].stats.rms_error


# ----------------------------------------------------------------- frame faults
def test_random_loss_of_20_percent_keeps_every_axis_controlled_and_every_lost_feedback_counted():
    m = run(["loss:p=0.2"], seconds=4.0)
    inj = m.injector
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.ENABLED, a.fault_reason
        sent = m.emulator.drives[a.node].counters.feedback_sent
        # every FEEDBACK the gateway did not get is counted, by its alive counter, except lost ones
        # after the last it received (none can be seen yet)
        assert sent - a.stats.feedback - a.stats.feedback_lost in range(0, 8)
        assert a.stats.feedback_lost > 0.15 * sent
        assert rms_error(m, name) < 3.0 * rms_error(clean(), name) + 2e-4
    assert inj.by_message[("loss", wire("FEEDBACK"))] > 0


def test_bursts_shorter_than_the_feedback_timeout_are_ridden_through_and_counted():
    m = run(["burst:p=0.02,length=6"], seconds=4.0)  # 6 frames of all drives: 2 cycles
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.ENABLED, a.fault_reason
        assert a.stats.feedback_lost > 0 and a.stats.missed_cycles > 0


def test_a_burst_longer_than_the_feedback_timeout_faults_that_axis_to_zero_torque_and_no_other():
    m = run(["loss:axis=front,p=1@1.0-1.04"], seconds=2.0)  # front silent 40 ms
    front = m.gateway.axes["front"]
    assert front.state == AxisState.FAULT and "feedback silent" in front.fault_reason
    t = first_fault_command(m, front.node)
    assert 1.0 + CFG.axes["front"].watchdog.feedback_timeout - PERIOD < t <= 1.0 + 0.02 + 3 * PERIOD
    for name in ("rear_left", "rear_right"):
        assert m.gateway.axes[name].state == AxisState.ENABLED
    m.run(2.2)
    assert m.emulator.drives[front.node].motor_torque == 0.0


def test_delay_and_jitter_within_a_cycle_keep_control():
    m = run(["delay:mean=0.0003,jitter=0.0012"], seconds=3.0)
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.ENABLED, a.fault_reason
        assert rms_error(m, name) < 3.0 * rms_error(clean(), name) + 2e-4


def test_a_delay_longer_than_a_cycle_ends_in_control_or_in_a_fault_at_zero_torque_never_unbounded():
    """The frames carry no time stamp, so data 5 ms old look fresh: the gateway cannot see the
    delay itself. What it promises is the bounds (checked by run) and its watchdogs."""
    m = run(["delay:mean=0.005,jitter=0.002"], seconds=3.0)
    assert m.injector.counts["delay"] > 1000
    check_controlled_or_cut(m, factor=3.0)


@pytest.mark.native_only("CiA 402: a TPDO repeated within a SYNC is one feedback of two frames, counted by the link, not by an alive counter")
def test_duplicates_are_dropped_by_their_alive_counter_and_counted_exactly():
    m = run(["duplicate:p=0.05"], seconds=3.0)
    inj = m.injector
    stale = sum(a.stats.stale_feedback for a in m.gateway.axes.values())
    assert stale == inj.by_message[("duplicate", "FEEDBACK")] + inj.by_message[("duplicate", "LOAD_FEEDBACK")] > 0
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.ENABLED, a.fault_reason
        assert a.stats.feedback_alive_gaps == 0
        assert rms_error(m, name) == pytest.approx(rms_error(clean(), name), rel=0.05)


@pytest.mark.native_only("CiA 402 drives send no alive counter: the SYNC each TPDO answers counts it")
def test_frames_swapped_within_a_cycle_are_all_taken_by_their_alive_counters():
    """The injector holds a frame back until the next one, which within a cycle is another
    stream's (another node's, or the load frame): each stream's counter still advances, so none
    is stale and none lost. (A frame overtaken by a newer one of its own stream is stale and
    dropped: tests/test_safety.py drives that by hand.)"""
    m = run(["reorder:p=0.05"], seconds=3.0)
    assert m.injector.counts["reorder"] > 50
    for name, a in m.gateway.axes.items():
        assert (a.stats.stale_feedback, a.stats.feedback_lost) == (0, 0), name
        assert a.state == AxisState.ENABLED, a.fault_reason
        assert rms_error(m, name) == pytest.approx(rms_error(clean(), name), rel=0.1)


def test_wrong_dlc_frames_are_each_counted_as_bad_and_ignored():
    m = run(["dlc:p=0.03"], seconds=3.0)
    assert m.gateway.port.bad_frames == m.injector.counts["dlc"] > 0
    for a in m.gateway.axes.values():
        assert a.state == AxisState.ENABLED, a.fault_reason


def test_corrupt_payloads_are_rejected_or_caught_by_a_watchdog_and_never_drive_torque_beyond_limits():
    """CAN's CRC catches corruption on a real wire; past it (a bad transceiver, a buggy bridge) a
    flipped bit is either a bad frame (reserved state, counted), an alive gap or stale frame
    (counted), a jump (the encoder watchdog faults the axis) or a low bit lost in the noise."""
    m = run(["corrupt:p=0.02,bits=1"], seconds=3.0, seed=3)
    counted = m.gateway.port.bad_frames + sum(a.stats.feedback_alive_gaps + a.stats.stale_feedback
                                              for a in m.gateway.axes.values())
    assert counted > 0
    check_controlled_or_cut(m, factor=3.0)


CORRUPTION_REASONS = ("encoder jumped", "drive left Enabled", "drive reports Fault", "encoders disagree",
                      "feedback silent", "following error", "drive EMCY")


def check_controlled_or_cut(m, factor):
    """Each axis either still tracks (within `factor` of the clean run's rms error) or faulted by
    a watchdog that names what it saw, and then its drive's torque is zero."""
    for name, a in m.gateway.axes.items():
        if a.state == AxisState.FAULT:
            assert any(r in a.fault_reason for r in CORRUPTION_REASONS), a.fault_reason
            assert m.emulator.drives[a.node].motor_torque == 0.0, name
        else:
            assert a.state == AxisState.ENABLED, (name, a.state)
            assert rms_error(m, name) < factor * rms_error(clean(), name) + 2e-4, name


# ----------------------------------------------------------------- drive faults
@pytest.mark.native_only("CiA 402 frames carry no alive counter to freeze (refused: test_cia402)")
def test_a_stale_alive_counter_is_no_feedback_the_axis_faults_within_the_timeout():
    m = run(["stale_alive:axis=rear_left@1.0"], seconds=1.5)
    a = m.gateway.axes["rear_left"]
    assert a.state == AxisState.FAULT and "feedback silent" in a.fault_reason
    assert first_fault_command(m, a.node) <= 1.0 + a.cfg.watchdog.feedback_timeout + 3 * PERIOD
    assert a.stats.stale_feedback > 0
    assert m.gateway.axes["front"].state == AxisState.ENABLED


@pytest.mark.parametrize("which", ["motor", "load"])
def test_a_stuck_encoder_is_caught_by_the_motor_load_cross_check(which):
    m = run([f"stuck_encoder:axis=front,which={which}@1.0"], seconds=3.0)
    a = m.gateway.axes["front"]
    assert a.state == AxisState.FAULT
    assert "disagree" in a.fault_reason or "following error" in a.fault_reason, a.fault_reason


def test_a_jumping_encoder_faults_the_axis_at_once():
    m = run(["encoder_jump:axis=front,step=0.02@1.0"], seconds=1.5)
    a = m.gateway.axes["front"]
    assert a.state == AxisState.FAULT and "jumped" in a.fault_reason
    assert first_fault_command(m, a.node) <= 1.0 + 2 * PERIOD


def test_a_drive_fault_is_reported_by_emcy_and_its_axis_goes_to_zero_torque():
    m = run(["drive_fault:axis=rear_right,code=encoder_fault@1.0"], seconds=1.5)
    a = m.gateway.axes["rear_right"]
    assert a.state == AxisState.FAULT and "EMCY 0x7305" in a.fault_reason
    assert first_fault_command(m, a.node) <= 1.0 + 2 * PERIOD
    assert m.emulator.drives[a.node].motor_torque == 0.0


def test_a_drive_bus_off_faults_its_axis_and_its_own_watchdog_cuts_the_torque():
    m = run(["bus_off:axis=front@1.0-1.3"], seconds=1.6)
    a = m.gateway.axes["front"]
    assert a.state == AxisState.FAULT and "feedback silent" in a.fault_reason
    drive = m.emulator.drives[a.node]
    assert drive.counters.watchdog_trips == 1 and drive.motor_torque == 0.0
    assert m.injector.by_message[("bus_off", wire("COMMAND"))] > 0
    assert all(m.gateway.axes[n].state == AxisState.ENABLED for n in ("rear_left", "rear_right"))


def test_every_drive_bus_off_under_the_supervisor_ends_in_fault_with_all_torque_zero():
    m = Machine(CFG, supervised=True, faults=["bus_off@3.0"], seed=0)
    m.run(3.5)
    assert m.supervised.supervisor.state.value == "fault"
    assert all(a.torque == 0.0 for a in m.gateway.axes.values())
    assert all(d.motor_torque == 0.0 for d in m.emulator.drives.values())


# ----------------------------------------------------------------- specs
@pytest.mark.parametrize("text, message", [
    ("nonsense", "unknown fault"),
    ("loss:p=2", "p must be in [0, 1]"),
    ("loss:q=1", "unknown parameter"),
    ("loss:p=x", "must be a number"),
    ("loss:p=nan", "finite"),
    ("loss@5-2", "END > START"),
    ("loss@x", "@START"),
    ("loss@1e400", "finite"),  # a fault at inf would never happen
    ("loss@1-inf", "finite"),
    ("stuck_encoder", "needs axis"),
    ("drive_fault:axis=front,code=melted", "unknown code"),
    ("burst:length=0", "length must be"),
    ("loss:dir=sideways", "dir must be"),
    ("loss:p", "PARAM=VALUE"),
])
def test_bad_fault_specs_are_refused_with_the_reason(text, message):
    with pytest.raises(FaultSpecError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_fault(text)


def test_a_fault_for_an_unknown_axis_or_encoder_is_refused():
    from emulator.core import EmulatorCore

    with pytest.raises(FaultSpecError, match="no axis 'nose'"):
        FaultInjector(EmulatorCore(CFG), [parse_fault("stale_alive:axis=nose")])


def test_fault_tables_from_a_file_read_like_the_text_form():
    faults = faults_from_tables([{"kind": "loss", "p": 0.1, "start": 1.0, "end": 2.0},
                                 {"kind": "drive_fault", "axis": "front", "start": 3}], "f.toml")
    assert faults == [parse_fault("loss:p=0.1@1-2"), parse_fault("drive_fault:axis=front@3")]
    with pytest.raises(FaultSpecError, match="f.toml: fault 1"):
        faults_from_tables([{"p": 1}], "f.toml")


def test_the_same_seed_gives_the_same_run():
    a, b = (run(["loss:p=0.1", "corrupt:p=0.01"], seconds=1.0, seed=7) for _ in range(2))
    assert [(t, bytes(f.data)) for t, _, f in a.frames] == [(t, bytes(f.data)) for t, _, f in b.frames]


def test_incoming_loss_reaches_the_drives_as_command_alive_gaps(profile):
    m = run(["loss:dir=in,p=0.1"], seconds=2.0)
    assert m.injector.by_message[("loss", wire("COMMAND"))] > 0
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())
    if profile == "native":  # CiA 402 RPDOs carry no alive counter for the drive to see a gap by
        assert sum(d.counters.command_alive_gaps for d in m.emulator.drives.values()) > 0


@pytest.mark.native_only("the native FEEDBACK and LOAD_FEEDBACK types")
def test_feedback_frames_in_a_trace_keep_their_types():
    # the injector passes the drives' frames through unchanged when no fault touches them
    m = run(["loss:p=0@0-0.001"], seconds=0.5)
    kinds = {type(msg) for t, msg in m.decoded(sender=1)}
    assert DriveFeedback in kinds and LoadFeedback in kinds


def test_emulate_takes_fault_specs_and_files_and_refuses_bad_ones_with_exit_2(tmp_path):
    import json

    from click.testing import CliRunner

    from gateway.cli import main

    table = tmp_path / "faults.toml"
    table.write_text('[[fault]]\nkind = "drive_fault"\naxis = "front"\nstart = 0.1\n')
    r = CliRunner().invoke(main, ["emulate", "-d", "0.3", "--inject", "loss:p=0.2", "--faults", str(table), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout.strip().splitlines()[-1])
    assert doc["injected"]["drive_fault"] == 1 and doc["drives"]["front"]["state"] == "fault"
    for bad in (["--inject", "loss:p=3"], ["--inject", "stale_alive:axis=nose"], ["--faults", str(tmp_path / "none.toml")]):
        r = CliRunner().invoke(main, ["emulate", "-d", "0.1", *bad])
        assert r.exit_code == 2 and "fault injection" in r.output, r.output
