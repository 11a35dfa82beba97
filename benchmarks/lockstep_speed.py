"""Lock-step speed: simulated seconds per wall second per axis, and the codec's cost per frame.

    python benchmarks/lockstep_speed.py [--seconds 3] [--runs 3]

Prints figures and ratios only; nothing here asserts a time (the machine is shared and noisy).
The goal for the bench is >= 50 simulated s per wall s per axis.
"""

from __future__ import annotations

import argparse
import math
import time

import can
import cantools

from gateway.bench.simulate import simulate
from gateway.config import load_preset
from gateway.protocol import DriveFeedback, DriveState, TorqueCommand
from gateway.fieldbus.codec import codec_for
from gateway.resources import dbc_path


def lockstep(preset: str, seconds: float, runs: int = 3) -> None:
    """The best of `runs` runs, after a short one that compiles (or loads) the physics kernel: the
    first run of a process otherwise counts numba's compilation as simulation."""
    cfg = load_preset(preset)
    simulate(cfg, 0.1)
    wall = math.inf
    for _ in range(runs):
        t0 = time.perf_counter()
        simulate(cfg, seconds)
        wall = min(wall, time.perf_counter() - t0)
    axes = len(cfg.axes)
    print(f"{preset:18s} {axes} axes, {cfg.cycle_hz:g} Hz cycle, {cfg.physics_hz:g} Hz physics: "
          f"{seconds:g} s simulated in {wall:.2f} s wall = {seconds / wall:.2f} x real time, "
          f"{seconds * axes / wall:.2f} simulated axis-s per wall s")


def codec(n: int = 20000) -> None:
    cfg = load_preset("motion-base-3dof")
    c = codec_for(cfg)
    fb = DriveFeedback(1, 0.1234, 0.05, DriveState.ENABLED, False, False, 7)
    cmd = TorqueCommand(1, 123.4, True, False, 9)
    frame_fb, frame_cmd = c.encode(fb), c.encode(cmd)
    db = cantools.database.load_file(str(dbc_path()))
    m_fb = db.get_message_by_frame_id(frame_fb.arbitration_id)
    data = bytes(frame_fb.data)
    for label, fn in (
        ("Codec.encode(FEEDBACK)", lambda: c.encode(fb)),
        ("Codec.decode(FEEDBACK)", lambda: c.decode(frame_fb)),
        ("Codec.encode(COMMAND)", lambda: c.encode(cmd)),
        ("Codec.decode(COMMAND)", lambda: c.decode(frame_cmd)),
        ("cantools decode_message", lambda: db.decode_message(m_fb.frame_id, data)),
        ("can.Message()", lambda: can.Message(arbitration_id=0x181, data=data, is_extended_id=False)),
    ):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        print(f"{label:26s} {(time.perf_counter() - t0) / n * 1e6:7.2f} µs/frame")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    ap.add_argument("--runs", type=int, default=3, help="runs per machine (the best is printed)")
    args = ap.parse_args()
    for preset in ("motion-base-3dof", "tue-dct-2006"):
        lockstep(preset, args.seconds, args.runs)
    codec()
