"""The CiA 402 profile: its state machine (one table, both sides), the link between its frames
and the axes, and the default machine on emulated CiA 402 drives."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from gateway.axis import AxisState
from gateway.config import ConfigError, load_preset
from gateway.fieldbus.links import Cia402Link
from gateway.protocol import DriveFeedback, DriveState, LoadFeedback, Sync, TorqueCommand
from gateway.protocol.cia402 import (
    CanopenSync, Cia402Command, Cia402Motion, Cia402Status, MasterHeartbeat, NmtCommand, NmtControl,
)
from gateway.protocol.cia402 import states as s402
from harness import Machine

S = s402.Cia402State
CFG = load_preset("motion-base-3dof-cia402")


# ------------------------------------------------------------------- the state machine
@pytest.mark.parametrize("state", list(S))
def test_every_state_survives_its_statusword(state):
    assert s402.state_of(s402.statusword(state)) is state
    assert s402.state_of(s402.statusword(state, limit=True, warning=True)) is state


def test_the_gateway_walks_a_drive_to_operation_enabled_in_three_controlwords_and_back_off():
    state, previous, words = S.SWITCH_ON_DISABLED, 0, []
    for _ in range(4):
        word = s402.controlword_for(state, enable=True, fault_reset=False)
        words.append(word)
        state, previous = s402.after(state, word, previous), word
    assert words[:3] == [0x06, 0x07, 0x0F] and state is S.OPERATION_ENABLED
    off = s402.controlword_for(state, enable=False, fault_reset=False)
    assert s402.after(state, off, previous) not in s402.POWERED


def test_a_fault_is_reset_only_by_the_rising_edge_of_bit_7():
    assert s402.after(S.FAULT, 0x80, 0x80) is S.FAULT  # held high: no edge
    assert s402.after(S.FAULT, 0x80, 0x00) is S.SWITCH_ON_DISABLED
    assert s402.controlword_for(S.FAULT, enable=True, fault_reset=False) == 0x00  # never enables a fault
    assert s402.controlword_for(S.FAULT, enable=False, fault_reset=True) == 0x80


def test_quick_stop_from_operation_enabled_and_its_way_out():
    assert s402.after(S.OPERATION_ENABLED, 0x02, 0x0F) is S.QUICK_STOP_ACTIVE
    assert s402.controlword_for(S.QUICK_STOP_ACTIVE, enable=False, fault_reset=False) == 0x00
    assert s402.after(S.QUICK_STOP_ACTIVE, 0x00, 0x02) is S.SWITCH_ON_DISABLED


# ----------------------------------------------------------------------------- the link
def test_two_tpdos_of_one_sync_make_one_feedback_counted_by_the_sync_they_answer():
    link = Cia402Link({1: True})
    first = link.outgoing([Sync(7)])
    assert isinstance(first[0], NmtControl) and first[0].command == NmtCommand.START
    assert isinstance(first[1], CanopenSync) and first[1].counter == 1
    enabled = s402.statusword(S.OPERATION_ENABLED, limit=True)
    assert link.incoming(Cia402Status(1, enabled, 0.5), 0.001) == []
    fb, lf = link.incoming(Cia402Motion(1, 0.25, 0.49), 0.001)
    assert fb == DriveFeedback(1, 0.5, 0.25, DriveState.ENABLED, True, False, 7)
    assert lf == LoadFeedback(1, 0.49, 7)
    assert link.incoming(Cia402Motion(1, 0.25, 0.49), 0.001) == []  # a repeat without its TPDO1: nothing
    link.outgoing([Sync(8)])
    assert link.incoming(Cia402Motion(1, 0.3, 0.5), 0.003) == []  # TPDO1 missing this cycle: no feedback


def test_a_command_becomes_the_controlword_of_the_drive_s_state_and_no_torque_before_operation():
    link = Cia402Link({1: False})
    link.incoming(Cia402Status(1, s402.statusword(S.SWITCHED_ON), 0.0), 0.0)
    (cmd,) = link.outgoing([TorqueCommand(1, 50.0, True, False, 0)])
    assert cmd == Cia402Command(1, 0x0F, 0.0)
    link.incoming(Cia402Status(1, s402.statusword(S.OPERATION_ENABLED), 0.0), 0.002)
    assert link.outgoing([TorqueCommand(1, 50.0, True, False, 1)]) == [Cia402Command(1, 0x0F, 50.0)]
    assert link.outgoing([TorqueCommand(1, 50.0, False, False, 2)]) == [Cia402Command(1, 0x06, 0.0)]


def test_the_gateway_heartbeat_is_the_canopen_one():
    from gateway.protocol import GatewayHeartbeat, GatewayState, NmtState

    assert Cia402Link({}).outgoing([GatewayHeartbeat(NmtState.OPERATIONAL, GatewayState.RUNNING)]) == [
        MasterHeartbeat(NmtState.OPERATIONAL)]


# ------------------------------------------------------------- the machine on CiA 402
def test_the_default_machine_on_cia402_drives_enables_and_follows_its_cue_like_the_native_one():
    runs = {}
    for name in ("motion-base-3dof", "motion-base-3dof-cia402"):
        m = Machine(load_preset(name))
        m.gateway.enable(0.0)
        m.run(6.0)
        assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values()), name
        runs[name] = {n: a.stats.rms_error for n, a in m.gateway.axes.items()}
    for axis, native in runs["motion-base-3dof"].items():
        # the RPDO's cycle of delay and the per-mille torque quantum cost a little, never much
        assert runs["motion-base-3dof-cia402"][axis] < 1.5 * native + 2e-4, axis


def test_cia402_drives_without_a_load_encoder_send_zero_in_its_place_and_the_machine_runs_on_the_motor_side(tmp_path):
    """TPDO2 carries the velocity beside the load encoder (0x60E4.1), which reads 0 on a drive
    without one: the frame still encodes and decodes, the velocity arrives, the zero is ignored."""
    from gateway.config import load_config
    from gateway.fieldbus.codec import codec_for

    path = tmp_path / "no-load-encoder.toml"
    path.write_text('base = "motion-base-3dof-cia402"\n[axis_defaults.encoder]\nload_counts_per_rev = 0\n')
    cfg = load_config(path)
    codec = codec_for(cfg)
    frame = codec.encode(Cia402Motion(1, 0.25, 0.0))
    assert frame.data[4:] == bytes(4)
    back = codec.decode(frame)
    assert back.velocity == pytest.approx(0.25, abs=1e-3) and back.load_position == 0.0
    m = Machine(cfg)
    m.gateway.enable(0.0)
    m.run(4.0)
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.ENABLED and not a.has_load_encoder, (name, a.fault_reason)
        assert 0.0 < a.stats.rms_error < 0.01, name  # following its cue on the motor encoder


def test_a_drive_fault_on_cia402_faults_its_axis_at_zero_torque_and_a_reset_brings_it_back():
    m = Machine(CFG, faults=["drive_fault:axis=front@1.0"])
    m.gateway.enable(0.0)
    m.run(1.5)
    front = m.gateway.axes["front"]
    assert front.state == AxisState.FAULT and "EMCY 0x2310" in front.fault_reason
    d = m.emulator.by_name["front"]
    assert d.motor_torque == 0.0 and m.emulator.canopen[d.node].state is S.FAULT
    assert m.gateway.axes["rear_left"].state == AxisState.ENABLED
    m.gateway.reset()
    m.run(1.7)
    assert m.emulator.canopen[d.node].state is S.SWITCH_ON_DISABLED and front.state == AxisState.DISABLED
    front.request_enable(m.runner.t)
    m.run(2.5)
    assert front.state == AxisState.ENABLED and m.emulator.canopen[d.node].state is S.OPERATION_ENABLED


def test_a_killed_gateway_on_cia402_ends_in_a_drive_fault_and_the_brake():
    m = Machine(CFG, gateway_silent_after=1.0)
    m.gateway.enable(0.0)
    m.run(3.0)
    for n, c in m.emulator.canopen.items():
        assert c.state is S.FAULT and c.drive.brake_on, n


def test_cia402_refuses_setpoints_over_can_and_the_gateway_s_own_node(tmp_path):
    from gateway.config import load_config

    path = tmp_path / "m.toml"
    path.write_text('base = "motion-base-3dof-cia402"\n[input]\nsource = "can"\n')
    with pytest.raises(ConfigError, match="SETPOINT"):
        load_config(path)
    path.write_text('base = "motion-base-3dof-cia402"\n[axis.front]\nnode = 127\n')
    with pytest.raises(ConfigError, match="axis.front.node"):
        load_config(path)


def test_run_on_the_cia402_preset_exits_0_with_every_axis_tracking():
    proc = subprocess.run([sys.executable, "-m", "gateway", "run", "-c", "motion-base-3dof-cia402", "-d", "3",
                           "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    for a in doc["axes"].values():
        assert a["fault"] is None and a["rms_error"] < 0.01 and a["feedback_received"] > 1000


FAULT_OUTCOMES = [  # (fault, the axes that must end faulted, with a word of the reason)
    ("loss:p=0.05", {}),
    ("duplicate:p=0.05", {}),
    ("delay:mean=0.0003,jitter=0.0012", {}),
    ("dlc:p=0.03", {}),
    ("stuck_encoder:axis=front,which=load@1.0", {"front": "disagree"}),
    ("encoder_jump:axis=front,step=0.05@1.0", {"front": "jumped"}),
    ("bus_off:axis=rear_left@1.0", {"rear_left": "feedback silent"}),
    ("drive_fault:axis=rear_right@1.0", {"rear_right": "EMCY"}),
]


ODRIVE_OUTCOMES = [  # an ODrive has no load encoder: its own faults where the others' need one
    (fault, faulted) for fault, faulted in FAULT_OUTCOMES if "which=load" not in fault and "drive_fault" not in fault] + [
    ("stuck_encoder:axis=front,which=motor@1.0", {"front": "following error"}),
    ("drive_fault:axis=rear_right@1.0", {"rear_right": "ODrive error"}),  # its heartbeat's axis error, no EMCY
    ("command_ignored:axis=front@1.0", {"front": "command path"}),  # its watchdog fed, its torque held
]
PROFILE_CASES = [(preset, fault, faulted) for preset in ("motion-base-3dof", "motion-base-3dof-cia402")
                 for fault, faulted in FAULT_OUTCOMES] + [
                ("motion-base-3dof-odrive", fault, faulted) for fault, faulted in ODRIVE_OUTCOMES]


@pytest.mark.parametrize("preset, fault, faulted", PROFILE_CASES,
                         ids=[f"{p.removeprefix('motion-base-3dof') or '-native'}{f}" for p, f, _ in PROFILE_CASES])
def test_faults_end_alike_on_every_profile(preset, fault, faulted):
    m = Machine(load_preset(preset), faults=[fault], seed=1)
    m.gateway.enable(0.0)
    m.run(3.0)
    for name, a in m.gateway.axes.items():
        if name in faulted:
            assert a.state == AxisState.FAULT and faulted[name] in a.fault_reason, (name, a.fault_reason)
            assert m.emulator.by_name[name].motor_torque == 0.0
        else:
            assert a.state == AxisState.ENABLED, (name, a.fault_reason)


@pytest.mark.parametrize("preset, fault", [("motion-base-3dof-odrive", "stuck_encoder:axis=front,which=load@1.0"),
                                           ("motion-base-3dof-odrive", "stale_alive:axis=front@1.0"),
                                           ("motion-base-3dof-cia402", "stale_alive:axis=front@1.0")])
def test_a_fault_the_profile_cannot_have_is_refused_before_the_run(preset, fault):
    from emulator.core import EmulatorCore
    from emulator.faults import FaultInjector, FaultSpecError, parse_fault

    with pytest.raises(FaultSpecError, match="no load encoder|no alive counter"):
        FaultInjector(EmulatorCore(load_preset(preset)), [parse_fault(fault)])


def test_a_frozen_alive_counter_is_refused_on_cia402_with_the_reason():
    from emulator.core import EmulatorCore
    from emulator.faults import FaultInjector, FaultSpecError, parse_fault

    with pytest.raises(FaultSpecError, match="no alive counter"):
        FaultInjector(EmulatorCore(CFG), [parse_fault("stale_alive:axis=front@1.0")])


def test_the_service_flow_on_cia402_drives_parks_arms_follows_estops_and_resets():
    from tests.test_machine import service_flow

    service_flow(CFG, followed=lambda axis: axis.load_position,
                 stopped=lambda emu: all(c.state not in s402.POWERED for c in emu.canopen.values()),  # at once
                 running_again=lambda emu: all(c.state is S.OPERATION_ENABLED for c in emu.canopen.values()))


def test_a_drive_watching_the_gateway_s_heartbeat_faults_when_it_stops_before_its_command_watchdog():
    """With the heartbeat consumer set (0x1016.1 = node 127, 30 ms; as `drives configure` writes
    it, shorter here) and the command watchdog long, a gateway whose heartbeat stops (but whose
    commands go on) ends in EMCY 0x8130 and a drive fault."""
    import dataclasses

    cfg = dataclasses.replace(CFG, heartbeat_period=0.01, axes={n: dataclasses.replace(
        a, drive=dataclasses.replace(a.drive, command_timeout=5.0)) for n, a in CFG.axes.items()})
    m = Machine(cfg)
    for c in m.emulator.canopen.values():
        c.sdo.values[(0x1016, 1)] = 0x7F << 16 | 30
    m.gateway.enable(0.0)
    m.run(1.0)
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())
    m.gateway._next_heartbeat = float("inf")  # the gateway's heartbeat stops; its commands go on
    m.run(1.2)
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.FAULT and "0x8130" in a.fault_reason, (name, a.fault_reason)
        assert m.emulator.canopen[a.node].state is S.FAULT


def test_a_bench_scenario_on_cia402_drives_gives_the_native_figures_within_the_cycle_of_delay():
    """ensica-balanced on both profiles: the RPDO's extra cycle and the per-mille torque quantum
    move the figures a little, never the best compensator. The motor-side adaptations' play
    estimates hang on crossing timing, and so their tracking and shock move more (here both
    improved for torque_inverse_motor: peak shock 3.9 against 5.9): for them only a bound is
    promised."""
    import gateway.bench.scenarios  # noqa: F401  (registers the scenarios)
    from gateway.bench.scenario import SCENARIOS
    from gateway.bench.variants import bench_profile

    results = {}
    for profile in ("native", "cia402"):
        with bench_profile(profile):
            runs = SCENARIOS["ensica-balanced"].run(lambda text: None)["runs"]
        results[profile] = {r["controller"]: r["metrics"] for r in runs if r["plant"] == "backlash"}
    native, cia = results["native"], results["cia402"]
    for controller, m in native.items():
        if controller.endswith("_motor"):
            assert cia[controller]["rms_error"] < 1.2 * m["rms_error"], controller
            assert cia[controller]["shock_peak"] < 1.2 * m["shock_peak"], controller
        else:
            assert cia[controller]["rms_error"] == pytest.approx(m["rms_error"], rel=0.15), controller
            assert cia[controller]["shock_peak"] == pytest.approx(m["shock_peak"], rel=0.2), controller
        assert cia[controller]["torque_rms"] == pytest.approx(m["torque_rms"], rel=0.03), controller
    by_error = sorted(native, key=lambda c: native[c]["rms_error"])
    assert by_error[0] == sorted(cia, key=lambda c: cia[c]["rms_error"])[0]


def test_an_e_stop_on_cia402_is_the_controlword_s_quick_stop_and_ends_powered_off():
    from gateway.machine import MachineState
    from tests.test_machine import Sender

    m = Machine(CFG, supervised=True)
    send = Sender(m)
    m.run(1.5, send)
    sup = m.supervised.supervisor
    sup.arm(m.runner.t)
    m.run(3.0, send)
    t0 = m.runner.t
    sup.estop(t0)
    m.run(t0 + 0.05, send)
    words = [msg.controlword for t, msg in m.decoded(since=t0, sender=0) if isinstance(msg, Cia402Command)]
    assert s402.Command.QUICK_STOP.value in words and all(w & 0x0F != 0x0F for w in words[3:])
    assert all(c.state is S.SWITCH_ON_DISABLED and c.drive.motor_torque == 0.0 for c in m.emulator.canopen.values())
    assert sup.state == MachineState.ESTOP
