"""What a jittering reference does to each compensator's torque: clean against quantised references.

    python benchmarks/reference_noise.py [--seconds 10] [--axis front]

Motion software sends positions as floats or scaled integers, and its velocities and accelerations
are differences of them: the gateway sees a reference that jitters by its quantum. Each position
controller of the default machine runs its bench cue in lock-step three times: with the clean cue,
and with the reference rounded to (1 µrad, 1e-4 rad/s, 1e-3 rad/s²) and to (10 µrad, 1e-3 rad/s,
1e-2 rad/s²). Printed per run: the cycle-to-cycle torque change (rms, N·m: the vibration the
pilot feels; the clean figure is the baseline of the same invocation), its ratio to the clean
run, the rms torque difference from the clean run, and the load's tracking error. Figures only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.bench.simulate import simulate  # noqa: E402
from gateway.bench.motions import RoundedSource  # noqa: E402
from gateway.bench.variants import only_axis, with_controller  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from gateway.control.registry import is_speed_loop  # noqa: E402
from gateway.motion.cue import MotionCue  # noqa: E402

QUANTA = ((1e-6, 1e-4, 1e-3), (1e-5, 1e-3, 1e-2))  # rad, rad/s, rad/s²
START = 2.0  # s: scored after


def figures(tr, clean=None) -> dict:
    sel = tr["t"] > START
    torque = tr["command"][sel]
    out = {"chatter": float(np.sqrt(np.mean(np.diff(torque) ** 2))),
           "rms_error_mrad": float(np.sqrt(np.mean((tr["theta_l"] - tr["ref_position"])[sel] ** 2)) * 1e3)}
    if clean is not None:
        out["torque_diff"] = float(np.sqrt(np.mean((torque - clean["command"][clean["t"] > START]) ** 2)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--axis", default="front", help="the axis of the default machine to run")
    args = ap.parse_args()
    base = load_preset("motion-base-3dof")
    if args.axis not in base.axes:
        ap.error(f"no axis {args.axis!r} (axes: {', '.join(base.axes)})")
    cfg = only_axis(base, args.axis)
    print(f"{'controller':20s} {'reference':30s} {'chatter N·m':>11s} {'x clean':>8s} {'torque diff N·m':>16s} "
          f"{'rms error mrad':>15s}")
    for name, controller in cfg.controllers.items():
        if is_speed_loop(controller.type):
            continue
        machine = with_controller(cfg, name)
        clean_tr = simulate(machine, args.seconds)[args.axis]
        clean = figures(clean_tr)
        print(f"{name:20s} {'clean':30s} {clean['chatter']:11.2f} {1.0:8.2f} {'':>16s} {clean['rms_error_mrad']:15.3f}")
        for quanta in QUANTA:
            f = figures(simulate(machine, args.seconds, motion=RoundedSource(MotionCue(cfg), quanta))[args.axis], clean_tr)
            label = "rounded to " + ", ".join(f"{q:g}" for q in quanta)
            print(f"{'':20s} {label:30s} {f['chatter']:11.2f} {f['chatter'] / clean['chatter']:8.2f} "
                  f"{f['torque_diff']:16.2f} {f['rms_error_mrad']:15.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
