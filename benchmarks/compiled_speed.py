"""The compiled control path against the pure-Python sources, in one run.

    python benchmarks/compiled_speed.py [--seconds 3] [--runs 3] [--rounds 3]

The installed lashgate (a wheel built with mypyc: `pip install .`) and this checkout's sources each
run the default machine in lock-step with the built-in emulator, in a process of their own (the
installed one isolated, `python -I`, so the checkout is not on its path), taking turns `rounds`
times so that both see the same machine. Each side prints the best of `runs` runs of `seconds`
simulated seconds: simulated axis-seconds per wall second and the process's CPU time per
axis-cycle (gateway, emulator and simulated bus together), untimed inside; then, in runs of their
own, the gateway core's CPU per axis-cycle (its calls timed with the process clock, less what the
timing itself costs, as in gateway_cpu.py). Then the ratios, compiled over pure. Figures only;
nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MEASURE = r"""
import json, math, sys, time
sys.path.append(sys.argv[3])  # this checkout's timing helper (after the side's own gateway)
import gateway.bench.simulate as lockstep
from gateway.build_info import build_info, describe, runs_compiled
from gateway.config import load_preset
from gateway.core import GatewayCore
from timing import time_spent_in, timer_cost

class TimedCore:
    # the gateway core as the lock-step runner sees it, its calls timed here: a compiled class's
    # methods cannot be wrapped in place
    def __init__(self, *args, **kwargs):
        self.core = GatewayCore(*args, **kwargs)
    def on_tick(self, t):
        return self.core.on_tick(t)
    def on_frame(self, frame, t):
        return self.core.on_frame(frame, t)
    def after_tick(self):
        return self.core.after_tick()
    def __getattr__(self, name):
        return getattr(self.core, name)

seconds, runs = float(sys.argv[1]), int(sys.argv[2])
cfg = load_preset("motion-base-3dof")
lockstep.simulate(cfg, 0.3)  # warm up (and load the emulator's compiled physics)
wall = cpu = core = math.inf
for _ in range(runs):
    w0, c0 = time.perf_counter(), time.process_time()
    lockstep.simulate(cfg, seconds)
    wall, cpu = min(wall, time.perf_counter() - w0), min(cpu, time.process_time() - c0)
cost = timer_cost(time.process_time)
lockstep.GatewayCore = TimedCore
for _ in range(runs):
    with time_spent_in(TimedCore, ("on_tick", "on_frame", "after_tick"), time.process_time) as spent:
        lockstep.simulate(cfg, seconds)
    core = min(core, spent[0] - spent[1] * cost)
axis_cycles = seconds * len(cfg.axes) * cfg.cycle_hz
info = build_info()
print(json.dumps({"describe": describe(info), "compiled": runs_compiled(info), "axis_s_per_s": seconds * len(cfg.axes) / wall,
                  "cpu_us_per_axis_cycle": cpu / axis_cycles * 1e6, "core_us_per_axis_cycle": core / axis_cycles * 1e6}))
"""


def measure(installed: bool, seconds: float, runs: int) -> dict:
    if installed:  # isolated, from outside the checkout: the wheel's modules
        cmd, cwd = [sys.executable, "-I", "-c", MEASURE], "/"
    else:  # the checkout first on the path: its sources
        cmd, cwd = [sys.executable, "-c", MEASURE], str(ROOT)
    out = subprocess.run(cmd + [str(seconds), str(runs), str(ROOT / "benchmarks")], capture_output=True, text=True,
                         cwd=cwd)
    if out.returncode != 0:
        raise SystemExit(f"compiled_speed: the {'installed' if installed else 'checkout'} side failed:\n"
                         + out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    ap.add_argument("--runs", type=int, default=3, help="runs per round and side (the best is kept)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds; the sides take turns")
    args = ap.parse_args()
    best: dict[str, dict] = {}
    for r in range(args.rounds):
        for side in ("compiled", "pure"):
            m = measure(side == "compiled", args.seconds, args.runs)
            print(f"round {r + 1}/{args.rounds} {side:8s} {m['axis_s_per_s']:6.1f} axis-s/s, CPU per axis-cycle "
                  f"{m['cpu_us_per_axis_cycle']:6.1f} µs, the gateway core's {m['core_us_per_axis_cycle']:5.1f} µs "
                  f"({m['describe']})", flush=True)
            kept = best.setdefault(side, m)
            best[side] = {"describe": m["describe"], "compiled": m["compiled"], "axis_s_per_s": max(kept["axis_s_per_s"], m["axis_s_per_s"]),
                          **{k: min(kept[k], m[k]) for k in ("cpu_us_per_axis_cycle", "core_us_per_axis_cycle")}}
    compiled, pure = best["compiled"], best["pure"]
    if not compiled["compiled"]:
        print(f"the installed lashgate is not compiled ({compiled['describe']}): install it with `pip install .`")
        return 1
    for side, m in best.items():
        print(f"best {side:8s} {m['axis_s_per_s']:6.1f} axis-s/s, CPU per axis-cycle {m['cpu_us_per_axis_cycle']:6.1f} µs, "
              f"the gateway core's {m['core_us_per_axis_cycle']:5.1f} µs")
    print("ratio compiled/pure: speed {:.2f}, CPU {:.2f}, the gateway core's CPU {:.2f}".format(
        compiled["axis_s_per_s"] / pure["axis_s_per_s"], compiled["cpu_us_per_axis_cycle"] / pure["cpu_us_per_axis_cycle"],
        compiled["core_us_per_axis_cycle"] / pure["core_us_per_axis_cycle"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
