"""Lock-step machines for tests: the real gateway and emulator cores, and a way to silence one."""

from __future__ import annotations


class Silenced:
    """A core whose output stops at `after` (a process killed, a cable pulled): it still
    receives, but nothing it returns reaches the bus any more."""

    def __init__(self, core, after: float):
        self.core, self.after = core, after

    def on_frame(self, frame, t):
        out = self.core.on_frame(frame, t)
        return [] if t >= self.after else out

    def on_tick(self, t):
        out = self.core.on_tick(t)
        return [] if t >= self.after else out

    def after_tick(self):
        after = getattr(self.core, "after_tick", None)
        if after is not None:
            after()


class HeldUp:
    """A core whose host holds it up from `start` for `length` s: it neither ticks nor reads the
    bus. What arrives meanwhile waits, as in a socket, and is handed over in order with its arrival
    times (the real-time runner's bus time) before anything after the hold-up."""

    def __init__(self, core, start: float, length: float):
        self.core, self.start, self.end = core, start, start + length
        self._waiting = []
        self._ticked = False

    def _held(self, t):
        return self.start <= t < self.end

    def _catch_up(self):
        out = []
        for frame, t in self._waiting:
            out += self.core.on_frame(frame, t)
        self._waiting = []
        return out

    def on_frame(self, frame, t):
        if self._held(t):
            self._waiting.append((frame, t))
            return []
        return self._catch_up() + self.core.on_frame(frame, t)

    def on_tick(self, t):
        self._ticked = not self._held(t)
        if not self._ticked:
            return []
        return self._catch_up() + self.core.on_tick(t)

    def after_tick(self):
        after = getattr(self.core, "after_tick", None)
        if after is not None and self._ticked:  # a tick held up did not happen
            after()


def _hold_ups(spec) -> list:
    """(start, length), or a list of them, or None: the list."""
    if spec is None:
        return []
    return [spec] if isinstance(spec[0], (int, float)) else list(spec)


class Machine:
    """Gateway and emulator cores of one config in lock-step, with a frame trace."""

    def __init__(self, cfg, gateway_silent_after=None, emulator_silent_after=None, supervised=False,
                 faults=(), seed=0, key=None, draw_session=None, gateway_held_up=None, emulator_held_up=None):
        """`gateway_held_up`, `emulator_held_up`: (start, length) of a hold-up of that core's host, or
        a list of them."""
        from emulator.core import EmulatorCore
        from gateway.core import GatewayCore
        from gateway.machine import SupervisedGateway
        from gateway.motion import MotionCue
        from gateway.runners.lockstep import LockStep

        self.cfg = cfg
        keys = {"key": key} if draw_session is None else {"key": key, "draw_session": draw_session}
        self.supervised = SupervisedGateway(cfg, **keys) if supervised else None
        self.gateway = self.supervised.gateway if supervised else GatewayCore(cfg, MotionCue(cfg))
        self.emulator = EmulatorCore(cfg)
        self.injector = None
        if faults:
            from emulator.faults import FaultInjector, parse_fault

            self.injector = FaultInjector(self.emulator, [parse_fault(f) if isinstance(f, str) else f for f in faults],
                                          seed)
        self.runner = LockStep()
        period = 1.0 / cfg.cycle_hz
        core = self.supervised or self.gateway
        gw = core if gateway_silent_after is None else Silenced(core, gateway_silent_after)
        em = self.injector or self.emulator
        em = em if emulator_silent_after is None else Silenced(em, emulator_silent_after)
        for start, length in _hold_ups(gateway_held_up):
            gw = HeldUp(gw, start, length)
        for start, length in _hold_ups(emulator_held_up):
            em = HeldUp(em, start, length)
        self.runner.add(gw, period)
        self.runner.add(em, self.emulator.tick_period, phase=period / 2)
        self.frames = []  # (t, sender index, frame)
        self.runner.trace = lambda t, sender, f: self.frames.append((t, sender, f))

    def run(self, until, on_tick=None):
        self.runner.run_until(until, on_tick)
        self.emulator.advance_to(until)  # the physics at `until` for the checks that read it (steps on demand)

    def decoded(self, since=0.0, sender=None):
        codec = self.gateway.codec
        return [(t, codec.decode(f)) for t, s, f in self.frames if t >= since and (sender is None or s == sender)]
