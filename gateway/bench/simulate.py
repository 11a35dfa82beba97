"""One lock-step run of a machine: gateway core and emulator core exchanging encoded frames.

The run starts in steady state at the cue's initial reference (plant settled, drives and axes
enabled, holding torque preloaded), as the papers' simulations do, and records what only a
simulation can see: the true angles and speeds, the gap, the shaft torque, the load acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import dataclasses

from gateway.bench.trace_rows import CHANNELS, TraceRows
from gateway.bench.variants import map_axes, with_shaft
from gateway.config import AxisConfig, MachineConfig
from gateway.core import GatewayCore
from gateway.motion import MotionCue
from gateway.runners.lockstep import LinkModel, LockStep
from emulator.core import EmulatorCore


@dataclass
class AxisTrace:
    data: dict[str, np.ndarray]
    contacts: list[tuple[float, float]]  # (t, closing speed) from the plant
    speed_loop: bool
    alpha: float
    seat_radius: float = 0.3  # m: seat motion per rad of load angle

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]


def zero_play(cfg: MachineConfig) -> MachineConfig:
    """The twin: the same machine with no play on any axis, and every compensator told so (a fixed
    compensation configured for the play would otherwise inject it into a machine that has none)."""
    return map_axes(with_shaft(cfg, backlash=0.0), _controller_without_play)


def _controller_without_play(a: AxisConfig) -> AxisConfig:
    c = a.controller
    if not hasattr(c, "play"):
        return a
    changes = {"play": 0.0}
    if getattr(c, "table", ()):
        changes["table"] = tuple(dataclasses.replace(p, play=0.0) for p in c.table)
    return dataclasses.replace(a, controller=dataclasses.replace(c, **changes))


def simulate(cfg: MachineConfig, duration: float, link: LinkModel = LinkModel(), motion=None,
             prepare=None) -> dict[str, AxisTrace]:
    """`motion`: a reference source (reference(axis, t)) in place of the machine's built-in cue,
    e.g. a bench.motions.MotionSource. `prepare(gateway)`: called once the steady start is set,
    before the first cycle (to start a controller from another state)."""
    cue = MotionCue(cfg) if motion is None else motion
    gateway = GatewayCore(cfg, cue)
    emulator = EmulatorCore(cfg)
    for name in gateway.axes:
        ref = cue.reference(name, 0.0)
        drive = emulator.by_name[name]
        torque = drive.settle(ref.position, ref.velocity, 0.0)
        emulator.start_enabled(name, torque, 0.0)
        gateway.start_enabled(name, torque, 0.0)
    if prepare is not None:
        prepare(gateway)
    period = 1.0 / cfg.cycle_hz
    runner = LockStep(link)
    gw_idx = runner.add(gateway, period)
    runner.add(emulator, emulator.tick_period, phase=period / 2)
    recorder = TraceRows(gateway.axes, emulator, gw_idx)
    runner.run_until(duration, recorder.on_tick)
    traces = {}
    for name, a in gateway.axes.items():
        arr = np.array(recorder.rows[name], dtype=np.float64).reshape(-1, len(CHANNELS))  # a copy of the doubles
        data = {ch: arr[:, i] for i, ch in enumerate(CHANNELS)}
        p = emulator.by_name[name].plant
        traces[name] = AxisTrace(data, list(p.contacts), a.speed_loop, p.alpha, cfg.axes[name].load.seat_radius)
    return traces
