"""The axis' watchdogs as pure functions: each takes what it checks and returns the reason for a
fault, or None. The axis calls them and takes the FAULT transition with the reason."""

from __future__ import annotations

from gateway.protocol import DriveState, ErrorCode
from gateway.protocol.emcy import emcy_words

_EPS = 1e-9  # a timeout reached exactly on a cycle boundary is not yet exceeded


def feedback_silence(t: float, last_feedback_t: float | None, since: float, timeout: float) -> str | None:
    """Feedback silent for longer than the timeout, counted from enabling when none came since."""
    last = last_feedback_t if last_feedback_t is not None and last_feedback_t >= since else since
    if t - last > timeout + _EPS:
        return f"feedback silent for {t - last:.3f} s (limit {timeout:g} s)"
    return None


def control_gap(gap: float, timeout: float) -> str | None:
    """The axis' loop ran `gap` s after its last run: the gateway itself was held up (drives that
    send on their own, as ODrive's do, were not silent meanwhile), and its torque was not updated."""
    if gap > timeout + _EPS:
        return (f"the gateway's loop did not run for {gap:.3f} s (limit watchdog.feedback_timeout {timeout:g} s): "
                f"the host held it up")
    return None


def stale_samples(age: float, timeout: float) -> str | None:
    """The cycle runs `age` s after the SYNC its drives sampled at (the kernel sends SYNC, and the
    loop fell behind it): samples older than the feedback timeout are as good as none."""
    if age > timeout + _EPS:
        return (f"the loop ran {age:.3f} s behind the SYNC its drives sampled at (limit watchdog.feedback_timeout "
                f"{timeout:g} s): the host did not keep the cycle")
    return None


def enable_overdue(t: float, since: float, timeout: float) -> str | None:
    if t - since > timeout + _EPS:
        return f"drive did not enable within {timeout:g} s"
    return None


def encoder_jump(which: str, step: float, speed: float, dt: float, limit: float, slack: float = 0.0) -> str | None:
    """A position step the reported speed cannot explain is an encoder fault, not motion.
    `slack`: what the axis' acceleration can add to the step over a sample interval longer than
    the nominal one (a host held the loop up), beyond the limit."""
    unexplained = step - speed * max(dt, 0.0)
    if abs(unexplained) > limit + slack:
        allowed = f" and {slack:.4f} rad its acceleration allows over the long interval" if slack >= 5e-5 else ""
        return (f"{which} encoder jumped {unexplained:+.4f} rad in {dt * 1e3:.1f} ms (beyond "
                f"watchdog.max_encoder_step {limit:g} rad{allowed})")
    return None


def drive_report(enabled: bool, state: DriveState, watchdog_tripped: bool) -> str | None:
    """What the drive's own state says about an active axis (`enabled`: past ENABLING)."""
    if state == DriveState.FAULT:
        return "drive reports Fault" + (" (its command watchdog tripped: commands stopped arriving, "
                                        "e.g. an earlier gateway was killed)" if watchdog_tripped else "")
    if enabled and state != DriveState.ENABLED:
        return f"drive left Enabled on its own (now {state.name})"
    return None


def emergency(error_code: int) -> str | None:
    if error_code == ErrorCode.NO_ERROR:
        return None
    return f"drive EMCY 0x{error_code:04X} ({emcy_words(error_code)})"


def following_error(speed_loop: bool, error: float, max_position_error: float, max_speed_error: float) -> str | None:
    """`error`: reference minus measurement of the controlled variable (speed or position)."""
    if speed_loop:
        if abs(error) > max_speed_error:
            return f"speed error {error:+.3f} rad/s beyond {max_speed_error:g} rad/s"
    elif abs(error) > max_position_error:
        return f"following error {error:+.4f} rad beyond {max_position_error:g} rad"
    return None


def encoder_disagreement(residual: float, limit: float, duration: float, allowed: float) -> str | None:
    """Motor and load encoders that disagree beyond the limit for longer than allowed."""
    if duration > allowed + _EPS:
        return (f"motor and load encoders disagree by {residual:+.4f} rad beyond the twist the torque explains "
                f"(watchdog.max_encoder_disagreement {limit:g} rad): an encoder is stuck or slipping")
    return None
