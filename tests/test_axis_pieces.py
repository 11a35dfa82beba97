"""The axis' pieces on their own, with hand-built messages: the transition table, the watchdogs
(pure functions), the feedback tracker and the encoder cross-check."""

from __future__ import annotations

import itertools

import pytest

from gateway.axis import AxisEvent, AxisState, AxisStateMachine, FeedbackTracker
from gateway.axis import watchdogs
from gateway.axis.cross_check import EncoderCrossCheck
from gateway.axis.states import TRANSITIONS
from gateway.config.schema import AxisModelConfig, DriveConfig
from gateway.protocol import DriveFeedback, DriveState, ErrorCode, LoadFeedback

D, G, E, F = AxisState.DISABLED, AxisState.ENABLING, AxisState.ENABLED, AxisState.FAULT


def test_fault_is_left_only_by_reset_and_never_towards_torque():
    for state, event in itertools.product(AxisState, AxisEvent):
        new = TRANSITIONS.get((state, event))
        if state is F:
            assert new in (None, D), (event, new)
            assert (new is D) == (event is AxisEvent.RESET)
    # every state can fault, and only ENABLE leads out of DISABLED towards ENABLING
    assert all(TRANSITIONS.get((s, AxisEvent.FAULT)) is F for s in (D, G, E))
    assert [k for k, v in TRANSITIONS.items() if v is G] == [(D, AxisEvent.ENABLE)]


def test_the_machine_records_each_fault_reason_once_and_clears_it_on_reset():
    reasons: list[str] = []
    m = AxisStateMachine(reasons)
    assert not m.fire(AxisEvent.DRIVE_ENABLED)  # no entry from DISABLED: nothing changes
    assert m.state is D
    assert m.fire(AxisEvent.ENABLE) and m.state is G
    assert m.fire(AxisEvent.FAULT, "feedback silent") and m.state is F
    assert not m.fire(AxisEvent.FAULT, "a second reason")  # latched: the first reason stands
    assert not m.fire(AxisEvent.ENABLE) and not m.fire(AxisEvent.START_ENABLED)
    assert (m.fault_reason, reasons) == ("feedback silent", ["feedback silent"])
    assert m.fire(AxisEvent.RESET) and m.state is D and m.fault_reason is None


@pytest.mark.parametrize("t, last, reason", [
    (1.020, 1.0, None),  # exactly the timeout: not yet
    (1.021, 1.0, "feedback silent for 0.021 s (limit 0.02 s)"),
    (1.021, None, "feedback silent for 0.021 s (limit 0.02 s)"),  # none since enabling at 1.0
    (1.021, 0.5, "feedback silent for 0.021 s (limit 0.02 s)"),  # an old frame counts from enabling
])
def test_feedback_silence(t, last, reason):
    assert watchdogs.feedback_silence(t, last, since=1.0, timeout=0.02) == reason


def test_the_other_watchdogs_name_what_they_saw():
    assert watchdogs.enable_overdue(1.5, 1.0, 0.5) is None
    assert watchdogs.enable_overdue(1.6, 1.0, 0.5) == "drive did not enable within 0.5 s"
    assert watchdogs.encoder_jump("motor", 0.011, 1.0, 0.002, 0.01) is None  # 0.009 unexplained
    assert "motor encoder jumped +0.0120 rad in 2.0 ms" in watchdogs.encoder_jump("motor", 0.014, 1.0, 0.002, 0.01)
    assert watchdogs.drive_report(True, DriveState.ENABLED, False) is None
    assert watchdogs.drive_report(False, DriveState.DISABLED, False) is None  # still enabling
    assert watchdogs.drive_report(True, DriveState.DISABLED, False) == "drive left Enabled on its own (now DISABLED)"
    assert "command watchdog tripped" in watchdogs.drive_report(False, DriveState.FAULT, True)
    assert watchdogs.emergency(ErrorCode.NO_ERROR) is None
    assert watchdogs.emergency(0x8611) == "drive EMCY 0x8611 (following error)"
    assert watchdogs.emergency(0x2345) == "drive EMCY 0x2345 (current (unlisted code))"
    assert watchdogs.emergency(0xFF01) == "drive EMCY 0xFF01 (device specific)"
    assert watchdogs.following_error(False, 0.05, 0.05, 1.0) is None
    assert watchdogs.following_error(False, -0.051, 0.05, 1.0) == "following error -0.0510 rad beyond 0.05 rad"
    assert watchdogs.following_error(True, 1.5, 0.05, 1.0) == "speed error +1.500 rad/s beyond 1 rad/s"


def fb(alive, position=0.0, velocity=0.0, state=DriveState.ENABLED):
    return DriveFeedback(1, position, velocity, state, False, False, alive)


def test_the_tracker_drops_stale_frames_and_measures_steps_by_the_alive_counter():
    tr = FeedbackTracker(0.0, 0.0, period=0.002, max_encoder_step=0.01, has_load_encoder=False)
    assert tr.take_feedback(fb(0, 0.0, 1.0), 0.0, True) == (True, None)
    # two cycles later by the counter (one frame lost), arriving late: the step is judged over 4 ms
    assert tr.take_feedback(fb(2, 0.004, 1.0), 0.009, True) == (True, None)
    assert tr.take_feedback(fb(2, 9.0), 0.010, True) == (False, None)  # a duplicate: dropped
    assert tr.motor_position == 0.004 and tr.feedback_alive.stale == 1 and tr.feedback_alive.lost == 1
    taken, jump = tr.take_feedback(fb(3, 0.5, 1.0), 0.012, True)
    assert taken and jump.startswith("motor encoder jumped")
    taken, jump = tr.take_feedback(fb(4, 2.0, 1.0), 0.014, False)  # inactive: a step does not matter
    assert taken and jump is None


def test_the_tracker_stops_taking_a_node_that_two_senders_answer_for():
    tr = FeedbackTracker(0.0, 0.0, period=0.002, max_encoder_step=1.0, has_load_encoder=False)
    for k in range(6):  # two interleaved sequences: 10, 200, 11, 201, ...
        tr.take_feedback(fb((10 + k // 2) if k % 2 == 0 else (200 + k // 2), 0.001 * k), 0.002 * k, False)
    assert tr.duplicate_node
    assert tr.take_feedback(fb(14, 5.0), 0.02, False) == (False, None)
    assert tr.motor_position != 5.0


def test_the_tracker_unwraps_and_is_complete_only_with_the_load_frame():
    tr = FeedbackTracker(10.0, 4.0, period=0.002, max_encoder_step=100.0, has_load_encoder=True)
    tr.take_feedback(fb(0, 4.9), 0.0, False)
    tr.take_feedback(fb(1, -4.9), 0.002, False)  # wrapped past +5
    assert tr.motor_position == pytest.approx(5.1)
    assert not tr.complete
    tr.take_load_feedback(LoadFeedback(1, 1.9, 0), 0.002, False)
    tr.take_load_feedback(LoadFeedback(1, -1.9, 1), 0.004, False)
    assert tr.load_position == pytest.approx(2.1) and tr.complete
    tr.new_cycle()
    assert not tr.complete


def test_the_cross_check_faults_a_stuck_load_encoder_after_its_time_but_not_a_transient():
    model = AxisModelConfig(motor_inertia=0.1, load_inertia=10.0, stiffness=1e5, backlash=0.004)
    cc = EncoderCrossCheck(model, DriveConfig(rated_torque=100.0, peak_torque=200.0), limit=0.005, allowed_time=0.01)
    cc.mark(0.0, 0.0, 0.0)
    dt = 0.002
    for k in range(4):  # 6 mrad apart for 8 ms: within the allowed time
        assert cc.update(0.0, 0.0, 0.006, 0.0, dt) is None, k
    assert cc.update(0.0, 0.0, 0.001, 0.0, dt) is None  # back within: the count starts again
    reasons = [cc.update(0.0, 0.0, 0.006, 0.0, dt) for _ in range(6)]
    assert reasons[:5] == [None] * 5 and reasons[5].startswith("motor and load encoders disagree by +0.0060 rad")


def test_a_late_sync_is_a_longer_sample_interval_not_an_encoder_jump():
    """The drives sample at each SYNC: after a SYNC the host sent 8 ms late, the load moved for
    10 ms, which its speed explains; a real 5 mrad jump is still caught."""
    speed, period = 1.0, 0.002
    tr = FeedbackTracker(0.0, 0.0, period=period, max_encoder_step=0.003, has_load_encoder=True)
    syncs = [0.0, 0.002, 0.004, 0.006, 0.016, 0.018, 0.020]  # the fifth SYNC went out 8 ms late
    reasons = []
    for k, ts in enumerate(syncs):
        tr.new_cycle(ts)
        tr.take_feedback(fb(k, speed * ts, speed), ts + 0.0002, True)
        reasons.append(tr.take_load_feedback(LoadFeedback(1, speed * ts, k), ts + 0.0002, True)[1])
    assert reasons == [None] * len(syncs)
    tr.new_cycle(0.022)
    tr.take_feedback(fb(len(syncs), speed * 0.022, speed), 0.0222, True)
    jump = tr.take_load_feedback(LoadFeedback(1, speed * 0.022 + 0.005, len(syncs)), 0.0222, True)[1]
    assert jump is not None and jump.startswith("load encoder jumped +0.0050 rad in 2.0 ms")


def test_an_answer_late_behind_bunched_syncs_is_timed_by_the_sync_it_answers():
    """A drive held up 12 ms answers SYNC 3 after SYNCs 4 and 5 went out 0.5 ms apart: its samples
    are still timed by the SYNCs they answer, in order (never by the last SYNC sent)."""
    speed = 1.0
    tr = FeedbackTracker(0.0, 0.0, period=0.005, max_encoder_step=0.003, has_load_encoder=True)
    syncs = [0.0, 0.005, 0.010, 0.015, 0.027, 0.0275, 0.028]
    answers = {0: 0.0002, 1: 0.0052, 2: 0.0102, 3: 0.0281, 4: 0.0283, 5: 0.0285, 6: 0.0290}  # SYNC -> arrival
    events = sorted([(t, "sync", k) for k, t in enumerate(syncs)] + [(t, "answer", k) for k, t in answers.items()])
    reasons = []
    for t, what, k in events:
        if what == "sync":
            tr.new_cycle(t)
        else:
            tr.take_feedback(fb(k, speed * syncs[k], speed), t, True)
            reasons.append(tr.take_load_feedback(LoadFeedback(1, speed * syncs[k], k), t, True)[1])
    assert reasons == [None] * len(syncs)
    assert tr.answer_lag_max == 3  # SYNC 3's answer came after SYNC 6 went out


def test_a_sync_sent_later_than_its_tick_was_timed_is_not_an_encoder_jump():
    """The host held the gateway up between a tick (timed 8 ms) and its SYNC's send (21.2 ms): the
    drive sampled then. Timed by the SYNCs the next step looks 30 mrad short; the nominal period
    explains it, so it is motion, not a jump (seen on udp_multicast beside two busy processes)."""
    speed = 0.25
    tr = FeedbackTracker(0.0, 0.0, period=0.002, max_encoder_step=0.01, has_load_encoder=True)
    ticks = [0.0, 0.002, 0.004, 0.006, 0.008, 0.0252]  # when the gateway thinks each SYNC went out
    sampled = [0.0, 0.002, 0.004, 0.006, 0.0212, 0.0252]  # when it did, and the drive sampled
    reasons = []
    for k, (tick, at) in enumerate(zip(ticks, sampled)):
        tr.new_cycle(tick)
        tr.take_feedback(fb(k, speed * at, speed), at + 0.0003, True)
        reasons.append(tr.take_load_feedback(LoadFeedback(1, speed * at, k), at + 0.0003, True)[1])
    assert reasons == [None] * len(ticks)


def test_a_load_that_speeds_up_with_its_motor_over_a_long_sample_interval_is_motion_not_a_jump():
    """The host held the gateway up 30 ms (within the feedback timeout) while the axis accelerated
    at 30 rad/s²: at the speed of the last 2 ms the load's step looks 13.5 mrad long, but the
    motor's reported speed rose as much, which explains it. A real 12 mrad jump on top is caught."""
    accel, period = 30.0, 0.002
    syncs = [0.0, 0.002, 0.004, 0.006, 0.036]  # the last SYNC went out after the 30 ms stall

    def run(extra: float) -> list:
        tr = FeedbackTracker(0.0, 0.0, period=period, max_encoder_step=0.01, has_load_encoder=True)
        reasons = []
        for k, ts in enumerate(syncs):
            tr.new_cycle(ts)
            tr.take_feedback(fb(k, 0.5 * accel * ts * ts, accel * ts), ts + 0.0002, True)
            position = 0.5 * accel * ts * ts + (extra if k == len(syncs) - 1 else 0.0)
            reasons.append(tr.take_load_feedback(LoadFeedback(1, position, k), ts + 0.0002, True)[1])
        return reasons

    assert run(0.0) == [None] * len(syncs)
    jumped = run(0.012)[-1]
    assert jumped is not None and jumped.startswith("load encoder jumped"), jumped


def test_over_a_long_interval_the_step_check_allows_what_the_acceleration_can_do_and_no_more():
    """Motor at rest at both ends of an 80 ms interval (a host held the gateway up): it may have
    moved a·T²/4 between them (0.16 rad at 100 rad/s²), not more; over the usual 2 ms, nothing
    is added to the limit."""
    def run(step: float, interval: float) -> str | None:
        tr = FeedbackTracker(0.0, 0.0, period=0.002, max_encoder_step=0.01, has_load_encoder=False,
                             max_acceleration=(100.0, 100.0))
        for k, ts in enumerate((0.0, 0.002, 0.004, 0.004 + interval)):
            tr.new_cycle(ts)
            jump = tr.take_feedback(fb(k, step if k == 3 else 0.0, 0.0), ts + 0.0002, True)[1]
        return jump

    assert run(0.15, 0.080) is None
    jumped = run(0.20, 0.080)
    assert jumped is not None and "jumped +0.2000 rad in 80.0 ms" in jumped and "0.1599 rad its acceleration" in jumped
    assert run(0.011, 0.002).startswith("motor encoder jumped +0.0110 rad in 2.0 ms (beyond watchdog.max_encoder_step 0.01 rad)")


def test_the_motor_s_acceleration_is_taken_over_the_time_between_its_samples():
    """After a hold-up the next sample is 80 ms after the last: the motor's 0.3 rad/s more is
    3.75 rad/s² (the encoder cross-check takes what accelerated the motor from it), not 0.3 rad/s
    over the loop's capped step of two cycles (75 rad/s², which on the default machine's 41.6
    kg·m² is a phantom 3 kN·m of shaft torque)."""
    tr = FeedbackTracker(0.0, 0.0, period=0.002, max_encoder_step=1.0, has_load_encoder=False)
    for k, (ts, v) in enumerate(((0.0, 0.0), (0.002, 0.0), (0.004, 0.0), (0.084, 0.3))):
        tr.new_cycle(ts)
        tr.take_feedback(fb(k, 0.0, v), ts + 0.0002, True)
    assert tr.motor_acceleration == pytest.approx(0.3 / 0.080)


def test_an_answer_twenty_cycles_behind_is_still_timed_by_the_syncs_it_answers():
    """SYNC 4 went out 24 ms after SYNC 3 (a host held the gateway up), and the drive, held up in
    turn, answers it only after SYNC 24: its sample is timed 24 ms after the last, not by the
    nominal period, however far behind it comes."""
    speed = 1.0
    tr = FeedbackTracker(0.0, 0.0, period=0.002, max_encoder_step=0.01, has_load_encoder=True)
    syncs = [0.0, 0.002, 0.004, 0.006, 0.030] + [0.030 + 0.002 * k for k in range(1, 21)]
    reasons = []
    for k, ts in enumerate(syncs):
        tr.new_cycle(ts)
        if k <= 3:
            tr.take_feedback(fb(k, speed * ts, speed), ts + 0.0002, True)
            reasons.append(tr.take_load_feedback(LoadFeedback(1, speed * ts, k), ts + 0.0002, True)[1])
    arrival = syncs[-1] + 0.0005
    reasons.append(tr.take_feedback(fb(4, speed * syncs[4], speed), arrival, True)[1])
    reasons.append(tr.take_load_feedback(LoadFeedback(1, speed * syncs[4], 4), arrival, True)[1])
    assert reasons == [None] * 6
    assert tr.answer_lag_max == 20
