"""Axis and drive state machines and the watchdogs on both sides, through the real cores."""

from __future__ import annotations

import dataclasses

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator.drive import DriveModel
from gateway.axis import AxisState, Unwrapper
from gateway.config import LimitsConfig
from gateway.control import TorqueLimiter
from gateway.protocol import DriveState, ErrorCode, TorqueCommand
from harness import Machine

GATEWAY, EMULATOR = 0, 1


def commands(machine, since=0.0):
    from gateway.protocol import TorqueCommand as TC
    return [(t, m) for t, m in machine.decoded(since, GATEWAY) if isinstance(m, TC)]


def test_axes_enable_through_the_handshake_and_follow_the_cue(default_cfg):
    m = Machine(default_cfg)
    m.gateway.enable(0.0)
    m.run(0.02)
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())
    assert all(d.state == DriveState.ENABLED for d in m.emulator.drives.values())
    m.run(3.0)
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.ENABLED
        assert abs(a.reference.position - m.emulator.by_name[name].plant.theta_l) < 0.01


def test_drive_watchdog_zeroes_torque_and_faults_when_the_gateway_goes_silent(default_cfg):
    m = Machine(default_cfg, gateway_silent_after=1.0)
    m.gateway.enable(0.0)
    m.run(1.0 + default_cfg.axes["front"].drive.command_timeout + 0.005)
    for d in m.emulator.drives.values():
        assert d.state == DriveState.FAULT
        assert d.watchdog_tripped and d.fault_code == ErrorCode.COMMAND_TIMEOUT
        assert d.actuator.torque == 0.0
    emcy = [msg for t, msg in m.decoded(1.0, EMULATOR) if type(msg).__name__ == "Emergency"]
    assert {e.error_code for e in emcy} == {ErrorCode.COMMAND_TIMEOUT}
    m.run(1.5)  # the fault is latched: torque stays off while the gateway is gone
    assert all(d.state == DriveState.FAULT and d.actuator.torque == 0.0 for d in m.emulator.drives.values())


def test_gateway_faults_and_sends_zero_torque_when_feedback_stops(default_cfg):
    m = Machine(default_cfg, emulator_silent_after=1.0)
    m.gateway.enable(0.0)
    timeout = default_cfg.axes["front"].watchdog.feedback_timeout
    m.run(1.0 + timeout + 2.0 / default_cfg.cycle_hz)
    for a in m.gateway.axes.values():
        assert a.state == AxisState.FAULT
        assert "feedback silent" in a.fault_reason
    m.run(1.2)
    late = commands(m, since=1.0 + timeout + 2.0 / default_cfg.cycle_hz)
    assert late and all(c.torque == 0.0 and not c.enable for t, c in late)


def test_a_drive_fault_faults_the_axis_until_an_explicit_reset(default_cfg):
    m = Machine(default_cfg)
    m.gateway.enable(0.0)
    m.run(0.5)
    m.runner.send(EMULATOR, m.emulator.inject_fault("rear_left", ErrorCode.ENCODER_FAULT, 0.5), 0.5)
    m.run(0.52)
    axis = m.gateway.axes["rear_left"]
    assert axis.state == AxisState.FAULT and "0x7305" in axis.fault_reason
    assert m.gateway.axes["front"].state == AxisState.ENABLED  # other axes are not touched here
    m.run(1.5)
    assert axis.state == AxisState.FAULT  # latched: no automatic recovery
    assert all(c.torque == 0.0 and not c.enable for t, c in commands(m, 0.52) if c.node == axis.node)
    m.gateway.reset()
    m.run(1.52)
    assert axis.state == AxisState.DISABLED
    assert m.emulator.by_name["rear_left"].state == DriveState.DISABLED
    m.gateway.enable(1.52)
    m.run(1.56)
    assert axis.state == AxisState.ENABLED
    # it starts from where the unpowered cabin drifted to, not with a jump to the cue
    offset = abs(axis.approach)
    m.run(1.8)
    assert axis.state == AxisState.ENABLED
    assert abs(axis.approach) < offset or axis.approach == 0.0
    limit = m.cfg.axes["rear_left"].limits.max_torque
    assert max(abs(c.torque) for t, c in commands(m, 1.52) if c.node == axis.node) <= limit


def test_enabling_far_from_the_reference_joins_it_at_the_approach_speed(default_cfg):
    m = Machine(default_cfg)
    for d in m.emulator.drives.values():
        d.plant.settle(0.08)  # the cabin stands 0.08 rad off the cue's start
    m.gateway.enable(0.0)
    m.run(0.02)
    a = m.gateway.axes["front"]
    assert a.state == AxisState.ENABLED and abs(a.approach) > 0.07
    speed = default_cfg.axes["front"].limits.approach_speed
    m.run(0.08 / speed + 0.2)
    assert a.state == AxisState.ENABLED and a.approach == 0.0
    plant = m.emulator.by_name["front"].plant
    assert abs(plant.theta_l - a.reference.position) < 0.01


def test_a_drive_that_cannot_enable_faults_the_axis_after_the_enable_timeout(default_cfg):
    m = Machine(default_cfg)
    m.emulator.by_name["front"].safe_torque_off = True
    m.gateway.enable(0.0)
    timeout = default_cfg.axes["front"].watchdog.enable_timeout
    m.run(timeout - 0.01)
    assert m.gateway.axes["front"].state == AxisState.ENABLING
    m.run(timeout + 0.01)
    assert m.gateway.axes["front"].state == AxisState.FAULT
    assert "did not enable" in m.gateway.axes["front"].fault_reason


def test_a_controller_that_returns_nan_faults_the_axis_with_zero_torque(default_cfg):
    class Broken:
        def reset(self, torque=0.0):
            pass

        def step(self, reference, feedback, dt):
            return math.nan

    m = Machine(default_cfg)
    m.gateway.axes["front"].controller = Broken()
    m.gateway.enable(0.0)
    m.run(0.05)
    a = m.gateway.axes["front"]
    assert a.state == AxisState.FAULT and "not finite" in a.fault_reason
    assert all(c.torque == 0.0 for t, c in commands(m) if c.node == 1)


def test_the_gateway_counts_frames_it_cannot_use_and_carries_on(default_cfg):
    import can
    m = Machine(default_cfg)
    m.gateway.enable(0.0)
    m.run(0.1)
    gw = m.gateway
    assert gw.on_frame(can.Message(arbitration_id=0x181, data=b"\x01", is_extended_id=False), 0.1) == []
    assert gw.on_frame(can.Message(arbitration_id=0x555, data=b"\x01", is_extended_id=False), 0.1) == []
    assert gw.port.bad_frames == 1 and gw.port.foreign_frames == 1
    m.run(0.3)
    assert all(a.state == AxisState.ENABLED for a in gw.axes.values())


def test_drive_model_state_machine(default_cfg):
    d = DriveModel("front", default_cfg.axes["front"])
    cmd = lambda torque=0.0, enable=False, reset=False, alive=0: TorqueCommand(1, torque, enable, reset, alive)
    assert d.state == DriveState.DISABLED
    d.on_command(cmd(10.0, enable=True), 0.0)
    assert d.state == DriveState.ENABLED
    d.on_command(cmd(0.0, enable=False, alive=1), 0.001)
    assert d.state == DriveState.DISABLED and d.actuator.torque == 0.0
    d.on_command(cmd(10.0, enable=True, alive=2), 0.002)
    assert d.check_watchdog(0.002 + default_cfg.axes["front"].drive.command_timeout + 0.001)
    assert d.state == DriveState.FAULT
    d.on_command(cmd(10.0, enable=True, alive=3), 0.2)
    assert d.state == DriveState.FAULT  # enable does not clear a fault
    emcy = d.on_command(cmd(reset=True, alive=4), 0.21)
    assert d.state == DriveState.DISABLED and emcy[0].error_code == ErrorCode.NO_ERROR
    d.on_command(cmd(math.inf, enable=True, alive=5), 0.22)
    assert d.state == DriveState.FAULT and d.fault_code == ErrorCode.INTERNAL_SOFTWARE


@given(st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(0.0, 0.01)), min_size=1, max_size=200))
def test_torque_limiter_never_exceeds_magnitude_or_slew(requests):
    lim = TorqueLimiter(LimitsConfig(max_torque=500.0, max_slew=20000.0))
    last = 0.0
    for torque, dt in requests:
        out = lim.apply(torque, dt)
        assert abs(out) <= 500.0
        assert abs(out - last) <= 20000.0 * dt + 1e-9
        last = out


def test_torque_limiter_refuses_non_finite_requests():
    lim = TorqueLimiter(LimitsConfig(max_torque=500.0, max_slew=20000.0))
    with pytest.raises(ValueError):
        lim.apply(math.nan, 0.002)


def test_unwrapper_follows_a_32_bit_wrap():
    u = Unwrapper(span=100.0)
    seq = [40.0, 49.0, -49.0, -40.0, 49.0]
    assert [u(x) for x in seq] == [40.0, 49.0, 51.0, 60.0, 49.0]


def _without_encoder_check(cfg):
    """A teleported plant is also an encoder fault (a jump, and motor and load encoders that
    disagree); with those checks out of the way, the loop's own error check decides."""
    from gateway.bench.variants import map_axes
    return map_axes(cfg, lambda a: dataclasses.replace(a, watchdog=dataclasses.replace(
        a.watchdog, max_encoder_step=10.0, max_encoder_disagreement=100.0)))


def test_a_runaway_axis_faults_on_its_following_error(default_cfg):
    m = Machine(_without_encoder_check(default_cfg))
    m.gateway.enable(0.0)
    m.run(0.5)
    drive = m.emulator.by_name["front"]
    drive.plant.theta_m += 0.2  # the motor is not where the gateway commands it (slipped coupling, lost counts)
    drive.plant.theta_l += 0.2
    m.run(0.51)
    a = m.gateway.axes["front"]
    assert a.state == AxisState.FAULT and "following error" in a.fault_reason
    assert all(c.torque == 0.0 and not c.enable for t, c in commands(m, 0.51) if c.node == 1)


def test_a_speed_loop_faults_on_its_speed_error(tue_cfg):
    m = Machine(_without_encoder_check(tue_cfg))
    m.gateway.enable(0.0)
    m.run(0.3)
    m.emulator.by_name["motor"].plant.omega_m += 150.0
    m.run(0.31)
    a = m.gateway.axes["motor"]
    assert a.state == AxisState.FAULT and "speed error" in a.fault_reason


def test_a_fault_left_in_a_drive_by_an_earlier_session_is_cleared_only_on_request(default_cfg):
    from gateway.protocol import ErrorCode as EC
    m = Machine(default_cfg)
    for d in m.emulator.drives.values():
        d.inject_fault(EC.COMMAND_TIMEOUT)  # what a killed gateway leaves behind
        d.watchdog_tripped = True
    m.gateway.enable(0.0)
    m.run(0.02)
    assert all(a.state == AxisState.FAULT and "watchdog tripped" in a.fault_reason for a in m.gateway.axes.values())

    m = Machine(default_cfg)
    for d in m.emulator.drives.values():
        d.inject_fault(EC.COMMAND_TIMEOUT)
    m.run(0.01)  # listen: the axes learn that their drives are in Fault
    m.gateway.reset()
    m.run(0.02)
    assert all(d.state == DriveState.DISABLED for d in m.emulator.drives.values())
    m.gateway.enable(0.02)
    m.run(0.06)
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())
