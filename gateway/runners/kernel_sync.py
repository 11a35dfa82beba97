"""SYNC sent by SocketCAN's broadcast manager (BCM), for `[bus] sync = "kernel"`.

The kernel sends the cycle's SYNC on its own high-resolution timer, so a gateway process held up
by its host no longer delays the SYNC, and with it every drive's sample. The kernel cycles
through the SYNC frames the gateway would have sent (the link's sync_messages: native counter 0
to 255, CANopen 1 to 240); the real-time runner ticks the gateway on each one it sees, in their
order, and leaves the core's own SYNC out of what it sends. What the gateway then does each
cycle (commands, watchdogs) is unchanged.

- A SYNC that is not one of the next few of the sequence, or that was on the bus (its receive
  timestamp) within half a period of the last, is not the kernel's: it goes to the core, which
  takes it for another master's and faults every axis.
- No SYNC for `loss_timeout` (the machine's shortest feedback timeout, at least LOSS_PERIODS
  periods) stops the runner with the failsafe (zero torque, Enable=0): without SYNC no drive
  samples, and no cycle runs. Before it judges so, the runner takes what waits in its socket: a
  loop its host held up finds the kernel's SYNCs of meanwhile there, and that is not a silence;
  and the time it was held up does not count (a host that stalls a virtual machine stalls the
  guest kernel's timer too, which then fires after the loop woke).
  But the drives sampled at those SYNCs: a cycle ticked more than an axis' feedback timeout
  after its SYNC faults that axis (zero torque), as a late feedback would.
- The task ends with the bus (python-can stops it at shutdown) or with the process (the kernel
  drops a closed socket's tasks), so no SYNC outlives the gateway.
"""

from __future__ import annotations

import can

LOSS_PERIODS = 3  # at least this many periods without a kernel SYNC before the runner stops
RESYNC_WINDOW = 4  # a SYNC this many places ahead in the sequence is still the kernel's (missed ones)
LOST = "no SYNC from the kernel's broadcast manager for "  # the loss message's start, then its silence in s


class KernelSyncLost(RuntimeError):
    """The broadcast manager's SYNC stopped coming."""


class KernelSync:
    def __init__(self, bus: can.BusABC, sequence: list[can.Message], period: float, loss_timeout: float = 0.0):
        if not sequence or len({f.arbitration_id for f in sequence}) != 1:
            raise ValueError("the SYNC sequence must be frames of one ID")
        self.bus, self.sequence, self.period = bus, sequence, period
        self.loss_timeout = max(loss_timeout, LOSS_PERIODS * period)
        self.id = sequence[0].arbitration_id
        self._payloads = [bytes(f.data) for f in sequence]
        self._next = 0
        # core time the kernel's silence counts from: the last kernel SYNC taken, or when listening
        # began (listen), moved on by the loop's excused stalls (excuse)
        self._heard_t: float | None = None
        self._last_stamp: float | None = None  # its receive timestamp
        self.task = None
        self.seen = 0  # kernel SYNCs taken
        self.missed = 0  # places of the sequence skipped (SYNCs this process did not see)

    def start(self) -> None:
        """Hand the sequence to the kernel. Raises RuntimeError where it cannot (no BCM)."""
        from can.interfaces.socketcan.socketcan import CyclicSendTask

        task = self.bus.send_periodic(self.sequence, self.period)
        if not isinstance(task, CyclicSendTask):  # python-can fell back to a thread: not the kernel
            task.stop()
            raise RuntimeError(f"{type(self.bus).__name__} has no broadcast manager: bus.sync = \"kernel\" "
                               "needs SocketCAN")
        self.task = task

    def stop(self) -> None:
        if self.task is not None:
            self.task.stop()
            self.task = None

    def take(self, frame: can.Message, t: float, stamp: float | None = None) -> bool:
        """True when frame is the kernel's next SYNC (the runner ticks); False for anything else.
        `stamp`: its receive timestamp (the time it was on the bus; without one, t)."""
        if frame.arbitration_id != self.id:
            return False
        on_bus = stamp if stamp else t
        if self._last_stamp is not None and on_bus - self._last_stamp < 0.5 * self.period:
            return False
        data = bytes(frame.data)
        n = len(self._payloads)
        for ahead in range(RESYNC_WINDOW):
            if self._payloads[(self._next + ahead) % n] == data:
                self.missed += ahead
                self._next = (self._next + ahead + 1) % n
                self._heard_t, self._last_stamp = t, on_bus
                self.seen += 1
                return True
        return False

    def listen(self, now: float) -> None:
        """The runner's loop starts listening at `now`: while no SYNC has come, the silence counts from here."""
        if not self.seen:
            self._heard_t = now

    def excuse(self, held: float) -> None:
        """The runner's loop was held up for `held` s: that time does not count as the kernel's
        silence (its SYNCs of meanwhile wait in the socket; a timer held up with the loop comes late)."""
        if self._heard_t is not None:
            self._heard_t += held

    def lost(self, now: float) -> str | None:
        """Why the kernel's SYNC counts as stopped at `now`, or None."""
        last = self._heard_t if self._heard_t is not None else now
        if now - last > self.loss_timeout:
            return (f"{LOST}{now - last:.3f} s of listening "
                    f"(limit {self.loss_timeout:g} s): no drive samples without it")
        return None
