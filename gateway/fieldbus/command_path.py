"""The command-path check of drives whose watchdog proves nothing about it (ODrive: any frame to
the axis feeds its watchdog). Sans-I/O.

While the axis is in closed loop the drive reports, at its own rate, the torque its controller
follows (ODrive's Get_Torques, Torque_Target). That torque must be one the gateway commanded
within the last `window` seconds (the report's own age and the bus transit), to float32
rounding. The check fails, with the reason in words, when the reports stop for `timeout`, or
when `mismatches` reports in a row name a torque the gateway did not command: the drive then
takes frames but does not follow them (another master, a mode changed behind the gateway's
back, a firmware that drops the setpoint), and its watchdog would never say so.
"""

from __future__ import annotations

from collections import deque


class CommandPathCheck:
    def __init__(self, report_period: float, cycle: float, mismatches: int = 3, timeout_reports: float = 5.0):
        self.window = 2.0 * report_period + 4.0 * cycle
        self.timeout = timeout_reports * report_period + 2.0 * cycle
        self.mismatches = mismatches
        self._sent: deque[tuple[float, float]] = deque()  # (t, torque) commanded in closed loop
        self._armed_since: float | None = None  # closed loop since (None: not in closed loop)
        self._last_report: float | None = None
        self._wrong = 0
        self.failed: str | None = None
        self.reports = 0

    def armed(self, t: float, closed_loop: bool) -> None:
        """The drive's state as its heartbeat last said: the check runs only in closed loop."""
        if closed_loop and self._armed_since is None:
            self._armed_since, self._last_report, self._wrong = t, None, 0
        elif not closed_loop:
            self._armed_since = None
            self._sent.clear()

    def commanded(self, t: float, torque: float) -> None:
        if self._armed_since is None:
            return
        self._sent.append((t, torque))
        while self._sent and self._sent[0][0] < t - self.window:
            self._sent.popleft()

    def reported(self, t: float, target: float) -> str | None:
        """A report of the torque the drive follows; the reason the path is broken, once, or None."""
        self.reports += 1
        if self._armed_since is None or self.failed:
            return None
        self._last_report = t
        sent = [torque for when, torque in self._sent if when >= t - self.window]
        if not sent or any(abs(target - torque) <= 1e-5 * abs(torque) + 1e-3 for torque in sent):
            self._wrong = 0
            return None
        self._wrong += 1
        if self._wrong < self.mismatches:
            return None
        self.failed = (f"command path: the drive follows {target:.2f} N·m, a torque not commanded in the last "
                       f"{self.window * 1e3:.0f} ms (last commanded {sent[-1]:.2f} N·m), {self._wrong} reports in a row")
        return self.failed

    def silent(self, t: float) -> str | None:
        """The reason, once, when the drive in closed loop has not reported for the timeout."""
        if self._armed_since is None or self.failed:
            return None
        since = self._last_report if self._last_report is not None else self._armed_since
        if t - since <= self.timeout:
            return None
        self.failed = (f"command path unproven: no Get_Torques report for {t - since:.3f} s (limit "
                       f"{self.timeout:.3f} s; set can.torques_msg_rate_ms to match drive.torques_rate)")
        return self.failed

    def reset(self) -> None:
        self.failed, self._wrong = None, 0
