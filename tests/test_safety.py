"""Safety regressions: a stop never re-enables, one alive-counter rule, any core exception ends in
Enable=0, and a second master or a second sender of one node is seen."""

from __future__ import annotations

import dataclasses
import threading

import can
import pytest

from gateway.axis import Axis, AxisState
from gateway.config import load_preset
from gateway.control import make_controller
from gateway.core import GatewayCore
from gateway.machine import MachineState
from gateway.motion import MotionCue
from gateway.protocol import DriveFeedback, DriveState, Sync, TorqueCommand
from gateway.protocol.alive import AliveCounter
from gateway.runners.realtime import CoreFailure, RealTimeRunner
from gateway.runners.session import emulated
from tests.harness import Machine

CFG = load_preset("motion-base-3dof")


def commands(machine, since=0.0):
    return [(t, m) for t, m in machine.decoded(since, sender=0) if isinstance(m, TorqueCommand)]


# ------------------------------------------------------------------ a stop never enables
class Booting:
    """A core that is deaf and mute until `ready_at` (a drive still booting), then itself."""

    def __init__(self, core, ready_at: float):
        self.core, self.ready_at = core, ready_at

    def on_frame(self, frame, t):
        return self.core.on_frame(frame, t) if t >= self.ready_at else []

    def on_tick(self, t):
        return self.core.on_tick(t) if t >= self.ready_at else []


def test_a_stop_before_the_drives_answered_never_enables_them():
    m = Machine(CFG, supervised=True)
    m.runner._nodes[1].core = Booting(m.emulator, ready_at=0.1)  # the drives answer only from 0.1 s
    sup = m.supervised.supervisor
    m.run(0.05)
    assert sup.state == MachineState.STARTING
    sup.stop(m.runner.t)
    m.run(0.5)
    assert sup.state == MachineState.STOPPING
    after = commands(m, since=0.05)
    assert after, "the stop cycles send commands"
    assert not any(c.enable for _, c in after), "a command after the stop carried Enable=1"
    assert all(c.torque == 0.0 for _, c in after)
    assert all(d.state == DriveState.DISABLED for d in m.emulator.drives.values())


def test_the_service_stopped_at_once_sends_only_enable_0(tmp_path):
    """The daemon's own stop path on a real (virtual) bus: stopped before any drive answered."""
    from gateway.runners.daemon import run_daemon
    import dataclasses

    cfg = dataclasses.replace(CFG, bus=dataclasses.replace(CFG.bus, channel="safety-stop"))
    log = tmp_path / "stop.log"
    result = run_daemon(cfg, 0.0, with_emulator=True, status_socket=None, log_path=log)
    assert result.core.supervisor.state == MachineState.STOPPING
    codec = result.gateway.codec
    sent = [codec.decode(f) for f in can.LogReader(str(log)) if not f.is_rx]
    cmds = [m for m in sent if isinstance(m, TorqueCommand)]
    assert cmds, "the stop cycles sent commands"
    assert not any(c.enable for c in cmds)


def test_nothing_enables_the_gateway_once_stopping():
    gw = GatewayCore(CFG, MotionCue(CFG))
    gw.stop()
    gw.enable(0.0)
    assert all(a.state == AxisState.DISABLED for a in gw.axes.values())
    assert gw.state.name == "STOPPING"


# ------------------------------------------------------------------ one alive-counter rule
def test_alive_counter_classifies_next_gap_duplicate_and_overtaken():
    c = AliveCounter()
    assert c.take(10) and c.take(11)
    assert c.take(14) and (c.gaps, c.lost, c.step) == (1, 2, 3)
    assert not c.take(14), "a duplicate is stale"
    assert not c.take(12), "an overtaken frame is stale"
    assert (c.stale, c.lost) == (2, 2)
    assert c.take(15) and c.step == 1
    assert c.take(16)


def test_alive_counter_wraps_and_takes_a_restart_but_latches_two_sources():
    c = AliveCounter()
    for v in (254, 255, 0, 1):
        assert c.take(v)
    assert c.gaps == 0
    restarted = AliveCounter()
    for v in range(100, 110):
        restarted.take(v)
    taken = [restarted.take(v) for v in (0, 1, 2, 3)]  # the old count stopped: a restart
    assert taken == [False, False, True, True] and restarted.restarts == 1 and not restarted.two_sources
    two = AliveCounter()
    a, b = 100, 0
    for _ in range(6):  # both go on: interleaved
        two.take(a)
        two.take(b)
        a, b = a + 1, b + 1
    assert two.two_sources


def _axis():
    ax = CFG.axes["front"]
    return Axis("front", ax, make_controller(ax, 1 / CFG.cycle_hz), 1e9, 1e9, 1 / CFG.cycle_hz)


def test_a_duplicate_feedback_on_an_idle_axis_counts_nothing_lost():
    a = _axis()
    assert a.state == AxisState.DISABLED
    fb = DriveFeedback(1, 0.0, 0.0, DriveState.DISABLED, False, False, 7)
    a.on_feedback(fb, 0.0)
    a.on_feedback(fb, 0.002)  # duplicate
    a.on_feedback(DriveFeedback(1, 0.0, 0.0, DriveState.DISABLED, False, False, 6), 0.004)  # overtaken
    assert a.stats.feedback_lost == 0
    assert a.stats.stale_feedback == 2


# ------------------------------------------------------------------ any core exception: Enable=0, exit 1
class Exploding:
    """A controller with a bug: after `after` steps it raises something no one expects."""

    def __init__(self, inner, after: int):
        self.inner, self.after, self.steps = inner, after, 0

    def reset(self, torque=0.0):
        self.inner.reset(torque)

    def step(self, reference, feedback, dt):
        self.steps += 1
        if self.steps > self.after:
            raise KeyError("a bug in a controller")
        return self.inner.step(reference, feedback, dt)


def test_a_controller_bug_ends_in_enable_0_on_every_axis_and_a_core_failure(tmp_path):
    from gateway.config import load_config

    # real time beside a threaded emulator: watchdogs with a busy host's margins (a 20 ms stall
    # would otherwise fault the axis before its controller ever reaches the bug)
    path = tmp_path / "machine.toml"
    path.write_text('base = "motion-base-3dof"\n[bus]\nchannel = "safety-explode"\n'
                    '[axis_defaults.watchdog]\nfeedback_timeout = 0.25\n[axis_defaults.drive]\ncommand_timeout = 2.0\n')
    cfg = load_config(path)
    gw = GatewayCore(cfg, MotionCue(cfg))
    front = gw.axes["front"]
    front.controller = Exploding(front.controller, after=100)
    spy = can.Bus(interface="virtual", channel=cfg.bus.channel)
    gw_bus = can.Bus(interface="virtual", channel=cfg.bus.channel)
    try:
        with emulated(cfg, True) as emulator:
            runner = RealTimeRunner(gw, gw_bus, 1 / cfg.cycle_hz)
            gw.enable(0.0)
            with pytest.raises(CoreFailure, match="KeyError"):
                runner.run(5.0)
            assert runner.failure and "a bug in a controller" in runner.failure
            last = {}
            for _ in range(100_000):  # what the spy saw: everything up to now, then the drives' heartbeats
                f = spy.recv(timeout=0.05)
                if f is None:
                    break
                msg = gw.codec.decode(f)
                if isinstance(msg, TorqueCommand):
                    last[msg.node] = msg
            assert set(last) == {a.node for a in gw.axes.values()}
            assert all(not c.enable and c.torque == 0.0 for c in last.values()), last
            for _ in range(100):  # the drives take the Enable=0 within 1 s (their 2 s command watchdog has not run out)
                if all(d.state != DriveState.ENABLED for d in emulator.drives.values()):
                    break
                threading.Event().wait(0.01)
            assert all(d.state != DriveState.ENABLED for d in emulator.drives.values())
    finally:
        spy.shutdown()
        gw_bus.shutdown()


# ------------------------------------------------------------------ a second master, a second sender
class Rogue:
    """Another master: sends SYNC (or a COMMAND to node 1) on the gateway's IDs from `start`."""

    def __init__(self, codec, start: float, kind: str = "sync"):
        self.codec, self.start, self.kind, self.n = codec, start, kind, 0

    def on_frame(self, frame, t):
        return []

    def on_tick(self, t):
        if t < self.start:
            return []
        self.n += 1
        msg = Sync(self.n % 256) if self.kind == "sync" else TorqueCommand(1, 5.0, True, False, self.n % 256)
        return [self.codec.encode(msg, t)]


class Echo:
    """A transport that loops every frame back to its sender (udp_multicast does)."""

    def __init__(self, owner_frames):
        self.owner_frames = owner_frames

    def on_frame(self, frame, t):
        return [frame] if frame.arbitration_id in self.owner_frames else []

    def on_tick(self, t):
        return []


@pytest.mark.parametrize("kind", ["sync", "command"])
def test_another_master_faults_every_axis_with_the_reason(kind):
    m = Machine(CFG)
    m.gateway.enable(0.0)
    m.runner.add(Rogue(m.gateway.codec, start=1.0, kind=kind), 0.01, phase=0.003)
    m.run(0.99)
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())
    m.run(1.1)
    assert m.gateway.foreign_master_frames >= 1
    for a in m.gateway.axes.values():
        assert a.state == AxisState.FAULT and a.fault_reason.startswith("another master on the bus"), a.fault_reason


def on_udp_multicast(cfg):
    """The machine on udp_multicast, the transport that echoes every frame to its sender."""
    return dataclasses.replace(cfg, bus=dataclasses.replace(cfg.bus, interface="udp_multicast",
                                                            channel="239.74.163.2"))


def _master_ids(m):
    return {m.gateway.codec.frame_id("SYNC")} | {m.gateway.codec.frame_id("COMMAND", a.node)
                                                 for a in m.gateway.axes.values()}


def test_the_gateways_own_echo_is_not_another_master():
    m = Machine(on_udp_multicast(CFG))
    m.runner.add(Echo(_master_ids(m)), 1.0)
    m.gateway.enable(0.0)
    m.run(2.0)
    assert m.gateway.foreign_master_frames == 0
    assert m.gateway.port.echoes > 0  # known by their bytes and dropped before decoding
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())


def test_on_a_transport_that_does_not_echo_a_copy_of_our_own_frame_is_another_master():
    """SocketCAN and the virtual bus never loop a frame back to its sender: a frame equal to one
    the gateway just sent is another node's (a second master repeating ours), not an echo."""
    m = Machine(CFG)
    assert not CFG.bus.echoes_own_frames
    m.runner.add(Echo(_master_ids(m)), 1.0, phase=0.5)
    m.gateway.enable(0.0)
    m.run(0.5)
    assert m.gateway.foreign_master_frames >= 1 and m.gateway.port.echoes == 0
    for a in m.gateway.axes.values():
        assert a.state == AxisState.FAULT and a.fault_reason.startswith("another master on the bus"), a.fault_reason


class LateEcho(Echo):
    """A transport that loops frames back `delay` s late (a busy host's udp_multicast)."""

    def __init__(self, owner_frames, delay):
        super().__init__(owner_frames)
        self.delay, self.held = delay, []

    def on_frame(self, frame, t):
        self.held += [(t, f) for f in super().on_frame(frame, t)]
        return []

    def on_tick(self, t):
        due = [f for sent, f in self.held if t - sent >= self.delay]
        self.held = [(sent, f) for sent, f in self.held if t - sent < self.delay]
        return due


def test_an_echo_cycles_late_of_frames_that_repeat_exactly_is_not_another_master():
    """CiA 402's RPDO1 has no counter: a drive held disabled gets the same frame every cycle, and
    an echo three cycles late brings back several copies sent before the first came back."""
    cfg = on_udp_multicast(load_preset("motion-base-3dof-cia402"))
    m = Machine(cfg)
    codec = m.gateway.codec
    ids = {codec.frame_id("RPDO1", a.node) for a in m.gateway.axes.values()}
    m.runner.add(LateEcho(ids, 3.0 / cfg.cycle_hz), 0.0005)
    m.run(0.5)  # disabled: the same RPDO1 (shutdown, zero torque) to every drive, every cycle
    m.gateway.enable(0.5)
    m.run(1.5)
    assert m.gateway.foreign_master_frames == 0, m.gateway.last_foreign_master
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())


def test_own_frames_takes_back_each_copy_once_and_forgets_after_the_window():
    from gateway.protocol.echo import OwnFrames

    def frame(data):
        return can.Message(arbitration_id=0x201, data=data, is_extended_id=False)

    own = OwnFrames(frozenset({0x201}), window=4)
    own.remember([frame(b"\x06\x00"), frame(b"\x06\x00")])
    assert own.is_echo(frame(b"\x06\x00")) and own.is_echo(frame(b"\x06\x00"))
    assert not own.is_echo(frame(b"\x06\x00"))  # a third copy was never sent: another master's
    own.remember([frame(b"\x07\x00")] + [frame(bytes([k])) for k in range(4)])
    assert not own.is_echo(frame(b"\x07\x00"))  # four frames went out after it: forgotten
    assert own.is_echo(frame(bytes([3])))


def test_two_drives_on_one_node_fault_it_as_a_duplicate_and_stop_its_values():
    from emulator.core import EmulatorCore

    m = Machine(CFG)
    m.gateway.enable(0.0)
    # a second set of drives on the same nodes, powered up 0.1 s later: its counters run 50 behind
    m.runner.add(Booting(EmulatorCore(CFG), ready_at=0.1), 1 / CFG.cycle_hz, phase=0.7 / CFG.cycle_hz)
    m.run(1.0)
    for a in m.gateway.axes.values():
        assert a.state == AxisState.FAULT and a.fault_reason.startswith(f"duplicate node {a.node}"), a.fault_reason
        assert a.duplicate_node
        before = a.motor_position
        a.on_feedback(DriveFeedback(a.node, before + 1.0, 0.0, DriveState.ENABLED, False, False,
                                    (a.stats.feedback_alive.last + 1) % 256), m.runner.t)
        assert a.motor_position == before, "a duplicated node's values are no longer taken"
