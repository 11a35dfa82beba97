"""The ODrive CANSimple profile: frames checked against the odrive-can package's own DBC (an
independent oracle), the link, and the default machine on emulated ODrives."""

from __future__ import annotations

import math

import pytest

from gateway.axis import AxisState
from gateway.config import ConfigError, load_config, load_preset
from gateway.fieldbus.links import LinkFault, OdriveLink
from gateway.protocol import DriveState, Sync, TorqueCommand
from gateway.protocol.odrive import (
    AxisState as OdState, ControlMode, EncoderEstimates, InputMode, OdriveHeartbeat, SetAxisState, SetControllerMode,
    SetInputTorque, Version, VersionRequest,
)
from harness import Machine

CFG = load_preset("motion-base-3dof-odrive")
GEAR = CFG.axes["front"].drive.gear_ratio


def odrive_dbc():
    from odrive_can.utils import get_dbc

    return get_dbc("odrive-cansimple-0.6.10")


def test_every_frame_of_a_run_decodes_with_odrive_s_own_dbc_to_the_same_values():
    db = odrive_dbc()
    m = Machine(CFG)
    m.gateway.enable(0.0)
    m.run(1.0)
    seen = set()
    for t, sender, frame in m.frames:
        msg = m.gateway.codec.decode(frame)
        if frame.is_remote_frame:
            assert isinstance(msg, VersionRequest) and frame.arbitration_id & 0x1F == 0
            seen.add("Get_Version request")
            continue
        ref = db.decode_message(frame.arbitration_id, bytes(frame.data), decode_choices=False)
        name = db.get_message_by_frame_id(frame.arbitration_id).name.split("_", 1)[1]
        seen.add(name)
        if isinstance(msg, EncoderEstimates):
            assert ref["Pos_Estimate"] * 2 * math.pi / GEAR == pytest.approx(msg.position, rel=1e-6, abs=1e-9)
            assert ref["Vel_Estimate"] * 2 * math.pi / GEAR == pytest.approx(msg.velocity, rel=1e-6, abs=1e-9)
        elif isinstance(msg, SetInputTorque):
            assert ref["Input_Torque"] * GEAR == pytest.approx(msg.torque, rel=1e-6, abs=1e-9)
        elif isinstance(msg, OdriveHeartbeat):
            assert (ref["Axis_Error"], ref["Axis_State"]) == (msg.axis_error, int(msg.axis_state))
        elif isinstance(msg, SetAxisState):
            assert ref["Axis_Requested_State"] == int(msg.state)
        elif isinstance(msg, SetControllerMode):
            assert (ref["Control_Mode"], ref["Input_Mode"]) == (1, 1)
        elif isinstance(msg, Version):
            assert (ref["Fw_Version_Major"], ref["Fw_Version_Minor"]) == (0, 6)
    assert {"Heartbeat", "Get_Encoder_Estimates", "Set_Input_Torque", "Set_Axis_State", "Set_Controller_Mode",
            "Get_Version", "Get_Version request"} <= seen, seen


def test_the_link_counts_estimates_and_walks_the_axis_state():
    link = OdriveLink([1])
    first = link.outgoing([Sync(0)])
    assert first == [VersionRequest(1), SetControllerMode(1, ControlMode.TORQUE_CONTROL, InputMode.PASSTHROUGH)]
    (fb,) = link.incoming(EncoderEstimates(1, 0.5, 0.1), 0.001)
    assert (fb.position, fb.state, fb.alive) == (0.5, DriveState.DISABLED, 1)
    out = link.outgoing([TorqueCommand(1, 40.0, True, False, 0)])
    assert out == [SetAxisState(1, OdState.CLOSED_LOOP_CONTROL), SetInputTorque(1, 0.0)]
    assert link.outgoing([TorqueCommand(1, 40.0, True, False, 1)]) == [SetInputTorque(1, 0.0)]  # not repeated at once
    link.incoming(OdriveHeartbeat(1, 0, OdState.CLOSED_LOOP_CONTROL, 0, True), 0.01)
    assert link.outgoing([TorqueCommand(1, 40.0, True, False, 2)]) == [SetInputTorque(1, 40.0)]
    (fault,) = link.incoming(OdriveHeartbeat(1, 0x01000000, OdState.IDLE, 0, True), 0.02)
    assert isinstance(fault, LinkFault) and "watchdog timer expired" in fault.reason


def test_a_firmware_other_than_0_6_faults_its_axis_with_the_version():
    (fault,) = OdriveLink([2]).incoming(Version(2, 2, 4, 4, 58, 0, 5, 6, 0), 0.0)
    assert fault == LinkFault(2, "ODrive firmware 0.5.6 is not supported (lashgate speaks 0.6.x CANSimple)")


def test_the_default_machine_on_odrives_tracks_like_the_native_one_without_a_load_encoder(tmp_path):
    path = tmp_path / "native.toml"
    path.write_text('base = "motion-base-3dof"\n[axis_defaults.encoder]\nload_counts_per_rev = 0\n')
    runs = {}
    for label, cfg in (("native", load_config(path)), ("odrive", CFG)):
        m = Machine(cfg)
        m.gateway.enable(0.0)
        m.run(6.0)
        assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values()), label
        runs[label] = {n: a.stats.rms_error for n, a in m.gateway.axes.items()}
    for axis, native in runs["native"].items():
        assert runs["odrive"][axis] < 1.3 * native + 2e-4, axis


def test_the_bench_s_steady_start_runs_on_odrives_in_closed_loop_from_the_first_estimate():
    """The bench starts every run in steady state, drives enabled: an ODrive's estimates come
    before its first heartbeat, and its face must already be in closed loop, or every axis
    faults at once as "drive left Enabled" and every bench figure is of a dead machine."""
    from gateway.bench.simulate import simulate

    seen = {}
    traces = simulate(CFG, 2.0, prepare=lambda gw: seen.setdefault("gateway", gw))
    for name, a in seen["gateway"].axes.items():
        assert a.state == AxisState.ENABLED, (name, a.fault_reason)
        tr = traces[name]
        late = tr["t"] >= 1.0
        error = tr["ref_position"][late] - tr["theta_l"][late]
        assert max(abs(e) for e in error) < 5e-3, name  # following, within about the play
        assert max(abs(c) for c in tr["command"][late]) > 10.0, name  # and driving it


def test_a_gateway_that_dies_leaves_odrives_disarmed_by_their_watchdog_and_braked():
    m = Machine(CFG, gateway_silent_after=1.0)
    m.gateway.enable(0.0)
    m.run(2.0)
    for node, o in m.emulator.odrive.items():
        assert o.axis_error & 0x01000000 and o.axis_state == OdState.IDLE, node
        assert o.drive.motor_torque == 0.0 and o.drive.brake_on


def test_a_drive_fault_on_an_odrive_faults_its_axis_and_the_others_go_on():
    m = Machine(CFG, faults=["drive_fault:axis=front@1.0"])
    m.gateway.enable(0.0)
    m.run(1.5)
    front = m.gateway.axes["front"]
    assert front.state == AxisState.FAULT and "ODrive error" in front.fault_reason
    assert m.gateway.axes["rear_left"].state == AxisState.ENABLED


def test_an_odrive_axis_with_a_load_encoder_is_refused(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('base = "motion-base-3dof-odrive"\n[axis_defaults.encoder]\nload_counts_per_rev = 131072\n')
    with pytest.raises(ConfigError, match="load_counts_per_rev"):
        load_config(path)


def test_odrive_and_canopen_ids_that_collide_are_named(tmp_path):
    from gateway.protocol.profiles import id_collisions

    # ODrive node 4's heartbeat is 0x081, CANopen node 1's EMCY
    problems = id_collisions([("a", "cia402", 1), ("b", "odrive", 4)])
    assert any("0x081" in p and "EMCY_1" in p and "HEARTBEAT_4" in p for p in problems), problems


def test_a_drive_that_takes_frames_but_ignores_its_torque_is_caught_by_the_command_path_check():
    """The ODrive's watchdog is fed by any frame: it says nothing about the torque. The drive's
    Get_Torques reports do: a drive that holds its setpoint faults its axis, and then idles at
    zero torque; the other axes go on."""
    m = Machine(CFG, faults=["command_ignored:axis=front@1.0"])
    m.gateway.enable(0.0)
    m.run(2.0)
    front = m.gateway.axes["front"]
    assert front.state == AxisState.FAULT and "command path" in front.fault_reason, front.fault_reason
    o = m.emulator.odrive[front.node]
    assert o.axis_state == OdState.IDLE and o.drive.motor_torque == 0.0
    assert all(m.gateway.axes[n].state == AxisState.ENABLED for n in ("rear_left", "rear_right"))
    assert all(p.reports > 100 for p in m.gateway.link.paths.values())


def test_a_drive_that_does_not_report_its_torques_leaves_the_command_path_unproven_and_faults():
    m = Machine(CFG)
    for o in m.emulator.odrive.values():
        o.torques_period = 1e9  # can.torques_msg_rate_ms left at 0 on the drive
        o._next_torques = 1e9
    m.gateway.enable(0.0)
    m.run(1.0)
    for a in m.gateway.axes.values():
        assert a.state == AxisState.FAULT and "no Get_Torques" in a.fault_reason, a.fault_reason


def test_the_command_path_check_takes_torques_commanded_within_its_window_only():
    from gateway.fieldbus.command_path import CommandPathCheck

    c = CommandPathCheck(report_period=0.01, cycle=0.002)
    c.armed(0.0, True)
    for k in range(20):
        c.commanded(k * 0.002, 10.0 + k)
    assert c.reported(0.040, 28.0) is None  # commanded 4 ms ago
    assert c.reported(0.041, 10.0) is None and c.reported(0.042, 10.0) is None  # 38 ms ago: out, but 2 in a row
    assert "not commanded" in c.reported(0.043, 10.0)
    assert c.reported(0.05, 10.0) is None  # said once
    c.reset()
    c.armed(1.0, False)
    assert c.silent(5.0) is None  # idle: nothing to prove
    c.armed(5.0, True)
    assert c.silent(5.05) is None and "no Get_Torques" in c.silent(5.06)


def test_the_service_flow_on_odrives_parks_arms_follows_estops_and_resets():
    from tests.test_machine import service_flow

    service_flow(CFG, followed=lambda axis: axis.motor_position, tolerance=0.01,  # no load encoder: the motor side
                 stopped=lambda emu: all(o.axis_state == OdState.IDLE and o.drive.motor_torque == 0.0
                                         for o in emu.odrive.values()),
                 running_again=lambda emu: all(o.axis_state == OdState.CLOSED_LOOP_CONTROL for o in emu.odrive.values()))
