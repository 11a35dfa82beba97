"""SYNC from the kernel's broadcast manager (`[bus] sync = "kernel"`): which SYNCs tick the
gateway, and what is refused. On a real BCM (vcan in the UML guest) in tests/test_crossproc.py."""

from __future__ import annotations

import threading
import time

import can
import pytest
from click.testing import CliRunner

from gateway.cli import main
from gateway.config import load_preset
from gateway.core import GatewayCore
from gateway.motion import MotionCue
from gateway.runners.bus import BusOpenError
from gateway.runners.kernel_sync import KernelSync
from gateway.runners.realtime import CoreFailure, RealTimeRunner

PERIOD = 0.002


@pytest.fixture
def bus():
    b = can.Bus(interface="virtual", channel="kernel-sync-test")
    yield b
    b.shutdown()


def sequence(preset="motion-base-3dof"):
    cfg = load_preset(preset)
    return GatewayCore(cfg, MotionCue(cfg)).sync_sequence()


def test_the_sequence_is_the_gateways_own_256_syncs_in_order():
    frames = sequence()
    assert len(frames) == 256 and {f.arbitration_id for f in frames} == {0x080}
    assert [f.data[0] for f in frames] == list(range(256))


def test_on_cia402_the_sequence_is_the_canopen_syncs_1_to_240_and_the_gateway_still_starts_the_drives():
    cfg = load_preset("motion-base-3dof-cia402")
    gw = GatewayCore(cfg, MotionCue(cfg))
    frames = gw.sync_sequence()
    assert len(frames) == 240 and {f.arbitration_id for f in frames} == {0x080}
    assert [f.data[0] for f in frames] == list(range(1, 241))
    # building it sent nothing through the link: the first cycle still starts every node (NMT
    # start, ID 0x000) and its own SYNC (the one the runner leaves to the kernel) is counter 1
    first = gw.on_tick(0.0)
    assert [(f.arbitration_id, bytes(f.data)) for f in first if f.arbitration_id in (0x000, 0x080)] == [
        (0x000, bytes([0x01, 0x00])), (0x080, bytes([1]))]


def test_kernel_syncs_tick_in_order_a_missed_one_is_counted_and_a_foreign_one_is_not_taken(bus):
    frames = sequence()
    ks = KernelSync(bus, frames, PERIOD)
    on_bus = [1000.0]

    def take(k, after=PERIOD, arbitration_id=0x080):
        on_bus[0] += after
        frame = can.Message(arbitration_id=arbitration_id, data=frames[k % 256].data, is_extended_id=False)
        return ks.take(frame, 0.0, on_bus[0])

    assert [take(0), take(1), take(2)] == [True, True, True]
    assert take(4) and ks.missed == 1  # SYNC 3 never reached this process: still the kernel's sequence
    assert not take(5, after=0.0002)  # on the bus 0.2 ms after the last: not the kernel's
    assert not take(77)  # out of the sequence: another master's
    assert not take(5, arbitration_id=0x181)  # not a SYNC at all
    assert take(5) and ks.seen == 5


def test_a_bus_without_a_broadcast_manager_is_refused_before_any_cycle(bus):
    cfg = load_preset("motion-base-3dof")
    gw = GatewayCore(cfg, MotionCue(cfg))
    runner = RealTimeRunner(gw, bus, PERIOD, kernel_sync=KernelSync(bus, gw.sync_sequence(), PERIOD))
    with pytest.raises(BusOpenError, match="no broadcast manager"):
        runner.run(0.05)
    assert runner.stats.ticks == 0 and runner.stats.frames_sent == 0


LOSS = 0.4  # s


class _TestKernel(KernelSync):
    """The kernel's part played by a thread of this test on the virtual bus: start() hands nothing to
    a broadcast manager."""

    def start(self) -> None:
        pass


class _Broadcaster(threading.Thread):
    """The broadcast manager's timer: one SYNC of the sequence per period on its grid, and a timer
    that fires late skips the periods it missed, never sends them in a burst (python-can's own
    periodic thread catches up in bursts, which the gateway rightly takes for another master)."""

    def __init__(self, frames, period: float):
        super().__init__(daemon=True)
        self.frames, self.period = frames, period
        self.bus = can.Bus(interface="virtual", channel="kernel-sync-test")
        self.halt = threading.Event()
        self.paused_until = 0.0  # monotonic time before which the timer does not fire (a stalled guest)

    def run(self) -> None:
        t0, k, n, last = time.monotonic(), 0, 0, -1.0
        while not self.halt.is_set():
            k += 1
            due = t0 + k * self.period
            delay = due - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            else:
                k = int((time.monotonic() - t0) / self.period)  # missed expiries are skipped
            if self.halt.is_set():
                break
            if time.monotonic() < self.paused_until:  # held up with the guest: it fires when that ends
                time.sleep(max(0.0, self.paused_until - time.monotonic()))
                t0, k = time.monotonic(), 0  # the expiries missed meanwhile are gone
            if time.monotonic() - last < 0.75 * self.period:  # fired late, the next expiry came early
                continue
            self.bus.send(self.frames[n % len(self.frames)])
            last = time.monotonic()
            n += 1

    def stop(self) -> None:
        self.halt.set()
        self.join()
        self.bus.shutdown()


def _kernel_session(bus, stall: float, silence_after: float | None = None, kernel_wakes_after: float | None = None):
    """The gateway ticked by SYNCs a broadcaster puts on the bus every PERIOD (loss_timeout 0.4 s:
    the broadcaster is a thread of this process, and a busy host can hold it up too).
    The job's work holds the loop up for `stall` s once, at 0.1 s; the broadcaster stops at
    `silence_after` s (None: never); with `kernel_wakes_after` it is held up with the loop and
    fires again that long after the loop woke. Returns (stats, the exception that ended the run
    or None)."""
    cfg = load_preset("motion-base-3dof")
    gw = GatewayCore(cfg, MotionCue(cfg))
    frames = gw.sync_sequence()
    kernel = _Broadcaster(frames, PERIOD)
    kernel.start()
    runner = RealTimeRunner(gw, bus, PERIOD, kernel_sync=_TestKernel(bus, frames, PERIOD, loss_timeout=LOSS))
    held = []

    def job(now):
        if now > 0.1 and not held:
            held.append(now)
            if kernel_wakes_after is not None:
                kernel.paused_until = time.monotonic() + stall + kernel_wakes_after
            time.sleep(stall)
        if silence_after is not None and now > silence_after:
            kernel.halt.set()

    try:
        runner.run(1.5, on_tick=job)
        return runner.stats, None
    except CoreFailure as exc:
        return runner.stats, exc
    finally:
        kernel.stop()


def test_a_loop_held_up_longer_than_the_loss_timeout_takes_the_syncs_that_came_meanwhile(bus):
    """Held up twice the loss timeout by its host while the kernel kept sending: the SYNCs wait in the
    socket, and the runner takes them before it judges the kernel silent (the UML guest stalls its
    processes so)."""
    stats, failure = _kernel_session(bus, stall=2 * LOSS)
    assert failure is None, failure
    assert stats.ticks > 100  # the cycles before, the piled-up ones and those after


def test_a_kernel_timer_held_up_with_the_loop_is_not_judged_silent_for_the_loop_s_own_stall(bus):
    """A virtual machine's host stalls the guest whole for twice the loss timeout: the kernel's
    timer fires again 0.1 s after the loop woke (a quarter of the loss timeout). Only the time the
    loop was listening counts as the kernel's silence, so the run goes on."""
    stats, failure = _kernel_session(bus, stall=2 * LOSS, kernel_wakes_after=LOSS / 4)
    assert failure is None, failure
    assert stats.ticks > 100


def test_a_kernel_that_stops_sending_still_stops_the_runner_at_zero_torque(bus):
    stats, failure = _kernel_session(bus, stall=0.0, silence_after=0.2)
    assert failure is not None and "no SYNC from the kernel" in str(failure)
    assert stats.ticks > 10


@pytest.mark.parametrize("preset, bus, message", [
    ("motion-base-3dof", 'interface = "virtual"\nsync = "kernel"', "needs SocketCAN's broadcast manager"),
    ("motion-base-3dof-odrive", 'interface = "socketcan"\nchannel = "vcan0"\nsync = "kernel"',
     "the odrive profile has none"),
])
def test_config_check_refuses_kernel_sync_where_it_cannot_work(tmp_path, preset, bus, message):
    from gateway.resources import preset_path
    base = tmp_path / "base.toml"
    base.write_text(preset_path(preset).read_text())
    path = tmp_path / "m.toml"
    path.write_text(f'base = "{base}"\n[bus]\n{bus}\n')
    r = CliRunner().invoke(main, ["config", "check", str(path)])
    assert r.exit_code == 2 and message in r.output, r.output


def test_config_check_takes_kernel_sync_on_socketcan_for_native_and_cia402_drives(tmp_path):
    from gateway.resources import preset_path
    for preset in ("motion-base-3dof", "motion-base-3dof-cia402"):
        base = tmp_path / f"{preset}.toml"
        base.write_text(preset_path(preset).read_text())
        path = tmp_path / "m.toml"
        path.write_text(f'base = "{base}"\n[bus]\ninterface = "socketcan"\nchannel = "vcan0"\nsync = "kernel"\n')
        r = CliRunner().invoke(main, ["config", "check", str(path)])
        assert r.exit_code == 0, r.output


SLOW_PERIOD = 0.005  # s: with the emulator's real-time thread beside it, the broadcaster thread of
# this process keeps a 5 ms grid well within its half period (a 2 ms one it does not on a busy host)


def _held_up_with_drives(bus, tmp_path, stall: float) -> dict:
    """The service's core and the built-in emulator in real time at 200 Hz, SYNC from a broadcaster;
    the axes enable and park; the job then holds the loop up for `stall` s once. Feedback timeout
    0.25 s (margins for a busy host), the drives' command timeout 2 s (they keep answering through
    the stall). Returns each axis' (state, fault reason) at 1.6 s; skips, with the reason, where the
    host itself held the loop up beyond the feedback timeout before that stall."""
    from gateway.config import load_config
    from gateway.machine import SupervisedGateway
    from gateway.runners.session import emulated

    path = tmp_path / "machine.toml"
    path.write_text(f'base = "motion-base-3dof"\ncycle_hz = {1 / SLOW_PERIOD}\nphysics_hz = 2000.0\n'
                    '[bus]\nchannel = "kernel-sync-test"\n'
                       '[axis_defaults.watchdog]\nfeedback_timeout = 0.25\n'
                       '[axis_defaults.drive]\ncommand_timeout = 2.0\n')
    cfg = load_config(path)
    service = SupervisedGateway(cfg)  # the service's core: it enables the axes and parks the cabin
    gw = service.gateway
    frames = gw.sync_sequence()
    with emulated(cfg, True):
        kernel = _Broadcaster(frames, SLOW_PERIOD)
        kernel.start()
        runner = RealTimeRunner(service, bus, SLOW_PERIOD,
                                kernel_sync=_TestKernel(bus, frames, SLOW_PERIOD, loss_timeout=LOSS))
        held = []

        def job(now):
            if now > 0.6 and not held:
                held.append({n: (a.state.name, a.fault_reason) for n, a in gw.axes.items()})
                time.sleep(stall)

        try:
            runner.run(1.6, on_tick=job)
        finally:
            kernel.stop()
    before = held[0] if held else {}
    late = [reason for state, reason in before.values() if state != "ENABLED"]
    if late and all("the host did not keep the cycle" in r for r in late):
        pytest.skip(f"the host held this process up before the test's own stall: {late[0]}")
    assert before and all(state == "ENABLED" for state, _ in before.values()), before
    return {n: (a.state.name, a.fault_reason) for n, a in gw.axes.items()}


def test_a_loop_that_fell_behind_the_kernels_sync_by_more_than_the_feedback_timeout_faults_its_axes(bus, tmp_path):
    """The SYNCs that piled up while the loop was held up 0.5 s are taken, but the drives sampled
    at them: samples older than the 0.25 s feedback timeout fault every axis, at zero torque. A
    loop held up 0.1 s goes on."""
    behind = _held_up_with_drives(bus, tmp_path, 0.5)
    assert all(state == "FAULT" and "behind the SYNC its drives sampled at" in reason
               for state, reason in behind.values()), behind
    kept = _held_up_with_drives(bus, tmp_path, 0.1)
    assert all(state == "ENABLED" for state, _ in kept.values()), kept


def test_frames_that_keep_the_loop_busy_are_not_a_stall_that_excuses_the_kernels_silence(bus):
    """Under kernel SYNC the runner also takes the frames that came together without a wait, but
    only while it would still listen: a flood of frames (here 500, 50 ms of the scripted clock's
    reads) with no SYNC among them is time the loop listened, and counts as the kernel's silence."""
    import re

    from tests.test_realtime_runner import ScriptedClock, send_flood  # the clock advances 0.1 ms every read

    cfg = load_preset("motion-base-3dof")
    gw = GatewayCore(cfg, MotionCue(cfg))
    send_flood("kernel-sync-test", 500)
    kernel = _TestKernel(bus, gw.sync_sequence(), PERIOD, loss_timeout=3 * PERIOD)
    runner = RealTimeRunner(gw, bus, PERIOD, clock=ScriptedClock(), kernel_sync=kernel)
    with pytest.raises(CoreFailure, match="no SYNC from the kernel") as lost:
        runner.run(1.0)
    silence = float(re.search(r"kernel's broadcast manager for ([0-9.]+) s", str(lost.value)).group(1))
    assert silence >= 0.045, f"{silence} s: the flood's time was excused as the loop's own stall"
    assert runner.stats.frames_received == 500
