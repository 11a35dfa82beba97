"""Where the gateway's and the emulator's CPU goes on SocketCAN: system calls per cycle, and start-up.

    tests/crossproc/uml-lane python benchmarks/guest_cost.py [--seconds 10] [--against REV]

Needs SocketCAN (vcan0 up): here, the User-Mode Linux guest, which traps every system call its
processes make. Prints, from one invocation:
- what one call costs here: a clock read, a `select` on a socket, a Python call for scale;
- the cores' own work per cycle on the lane's machine, stepped in lock-step in this process (no
  bus, so no system calls): what the two processes would cost without their I/O;
- `lashgate emulate` and the service (`lashgate run`, parked) on the vcan lane's machine for
  `--seconds`: each process's CPU per cycle, and its clock reads (time.time, time.monotonic,
  time.perf_counter) and `select` calls per cycle by caller, counted by wrapping those functions
  in the process before python-can is imported;
- the gateway's start-up on vcan0 without drives (a 0.5 s run: wall, CPU, peak memory) for this
  checkout and REV (default HEAD~1), each three times in turn.
Figures only; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from revision import ROOT, RevisionError, checked_out  # benchmarks/revision.py

sys.path.insert(0, str(ROOT / "tests" / "crossproc"))

from driver import write_config  # noqa: E402  (the vcan lane's machine)

COUNTED = r"""
import collections, json, select, sys, time
root = sys.argv[2] + "/"
counts = collections.Counter()
def wrap(mod, name):
    f = getattr(mod, name)
    def counted(*a, **k):
        code = sys._getframe(1).f_code
        where = code.co_filename.split("site-packages/")[-1].replace(root, "")
        counts[f"{name} in {where}:{code.co_name}"] += 1
        return f(*a, **k)
    setattr(mod, name, counted)
for n in ("time", "monotonic", "perf_counter"):
    wrap(time, n)
wrap(select, "select")
out, sys.argv = sys.argv[1], ["lashgate"] + sys.argv[3:]
from gateway.cli import main
try:
    main()
finally:
    with open(out, "w") as f:
        json.dump(dict(counts), f)
"""


def call_cost(fn, n: int) -> float:
    """µs per call of fn, on the process clock."""
    c0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - c0) / n * 1e6


def costs() -> dict:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setblocking(False)
    try:
        return {"python call": call_cost(lambda: None, 20000), "time.monotonic": call_cost(time.monotonic, 20000),
                "time.time": call_cost(time.time, 20000),
                "select (ready check)": call_cost(lambda: select.select([s], [], [], 0), 5000)}
    finally:
        s.close()


def core_cost(work: Path, seconds: float = 3.0) -> dict:
    """µs of CPU per cycle in the gateway's and the emulator's cores, lock-step on the lane's machine:
    both together with nothing timed inside the run (the whole lock-step, its runner included);
    then each core's, as timed and less what the timing itself costs on each timed call
    (timing.timer_cost). In the guest each read of the process clock is a trapped system call of
    tens of µs and the clock advances in coarse ticks, so the split is rough: the untimed total
    is the figure to trust."""
    from timing import time_spent_in, timer_cost  # benchmarks/timing.py
    from emulator.core import EmulatorCore
    from gateway.bench.simulate import simulate
    from gateway.config import load_config
    from gateway.core import GatewayCore

    work.mkdir(parents=True)
    path = write_config(work, "socketcan", slow=True)
    path.write_text(path.read_text().replace('interface = "socketcan"', 'interface = "virtual"'))
    cfg = load_config(path)
    simulate(cfg, 0.3)  # warm up (the emulator's kernel compiled or loaded)
    cost = timer_cost(time.process_time, calls=2000)
    keys = ("gateway", "emulator", "gateway_as_timed", "emulator_as_timed", "both_untimed")
    best = dict.fromkeys(keys, float("inf"))
    for _ in range(3):  # both cores together, nothing timed inside: one clock read on each side of the run
        c0 = time.process_time()
        simulate(cfg, seconds)
        best["both_untimed"] = min(best["both_untimed"], time.process_time() - c0)
    for _ in range(3):
        with time_spent_in(GatewayCore, ("on_tick", "on_frame", "after_tick"), time.process_time) as g, \
                time_spent_in(EmulatorCore, ("on_tick", "on_frame"), time.process_time) as e:
            simulate(cfg, seconds)
        run = {"gateway": g[0] - g[1] * cost, "emulator": e[0] - e[1] * cost,
               "gateway_as_timed": g[0], "emulator_as_timed": e[0]}
        for k, v in run.items():
            best[k] = min(best[k], v)
    cycles = seconds * cfg.cycle_hz
    return {**{k: v / cycles * 1e6 for k, v in best.items()}, "timer_cost": cost * 1e6,
            "gateway_timed_calls": g[1] / cycles, "emulator_timed_calls": e[1] / cycles}


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def session(work: Path, seconds: float) -> dict:
    """The parked service and the emulator on vcan0, each counting its clock reads and polls."""
    work.mkdir(parents=True)
    cfg = write_config(work, "socketcan", slow=True)
    counted = [sys.executable, "-c", COUNTED]
    emulator = subprocess.Popen(counted + [str(work / "emulator.json"), str(ROOT), "emulate", "--config", str(cfg),
                                           "--json"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    time.sleep(0.5)
    gateway = subprocess.Popen(counted + [str(work / "gateway.json"), str(ROOT), "run", "--config", str(cfg),
                                          "-d", str(seconds), "--json"],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    time.sleep(min(3.0, seconds / 3))  # both past their start-up
    e0, t0 = cpu_seconds(emulator.pid), time.monotonic()
    g0 = cpu_seconds(gateway.pid)
    time.sleep(seconds / 3)
    span = time.monotonic() - t0
    shares = {"gateway": (cpu_seconds(gateway.pid) - g0) / span, "emulator": (cpu_seconds(emulator.pid) - e0) / span}
    out, _ = gateway.communicate(timeout=seconds + 120)
    emulator.terminate()
    emu_out, _ = emulator.communicate(timeout=60)
    summary = json.loads(out) if out.strip() else {}
    emu_summary = json.loads(emu_out) if emu_out.strip() else {}
    cycles = {"gateway": summary.get("cycles") or 0, "emulator": emu_summary.get("ticks") or 0}
    result = {"gateway_returncode": gateway.returncode, "late_cycles": summary.get("late_cycles"),
              "cycles": cycles["gateway"]}
    for name in ("gateway", "emulator"):
        counts = json.loads((work / f"{name}.json").read_text()) if (work / f"{name}.json").exists() else {}
        n = max(cycles[name], 1)
        result[name] = {"cpu_share": shares[name], "cpu_per_cycle_us": shares[name] / summary.get("cycle_hz", 200.0) * 1e6,
                        "clock_reads_per_cycle": sum(v for k, v in counts.items() if not k.startswith("select")) / n,
                        "selects_per_cycle": sum(v for k, v in counts.items() if k.startswith("select")) / n,
                        "by_caller": {k: v / n for k, v in sorted(counts.items(), key=lambda kv: -kv[1]) if v / n >= 0.5}}
    return result


SELF_USAGE = r"""
import json, resource, sys
out, sys.argv = sys.argv[1], ["lashgate"] + sys.argv[2:]
from gateway.cli import main
try:
    main()
finally:
    u = resource.getrusage(resource.RUSAGE_SELF)
    # the peak of this process's own memory (ru_maxrss would carry the forking parent's over exec)
    hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
    with open(out, "w") as f:
        json.dump({"cpu_s": u.ru_utime + u.ru_stime, "max_rss_mib": hwm / 1024}, f)
"""


def start_up(root: Path, cfg: Path, out: Path) -> dict:
    """A 0.5 s run of the gateway from `root` on vcan0 with no drives (it faults them: exit 1)."""
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-c", SELF_USAGE, str(out), "run", "--config", str(cfg), "-d", "0.5"], cwd=root,
                   capture_output=True, env=dict(os.environ, PYTHONPATH=str(root)))
    return {"wall_s": time.monotonic() - t0, **json.loads(out.read_text())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="length of the counted session")
    ap.add_argument("--against", default="HEAD~1", help="the revision whose start-up to compare (default HEAD~1)")
    args = ap.parse_args()
    if not Path("/sys/class/net/vcan0").exists():
        print("guest_cost: needs SocketCAN vcan0: run it as tests/crossproc/uml-lane python benchmarks/guest_cost.py",
              file=sys.stderr)
        return 2
    print("one call (µs of CPU):", ", ".join(f"{k} {v:.2f}" for k, v in costs().items()))
    with tempfile.TemporaryDirectory(prefix="lashgate-guest-cost-") as tmp:
        work = Path(tmp)
        cores = core_cost(work / "cores")
        print(f"the cores' own work, lock-step (the gateway enabled, on its cue): {cores['both_untimed']:.0f} µs of "
              f"CPU per cycle together, untimed; split by timing each call: gateway {cores['gateway']:.0f} µs, "
              f"emulator {cores['emulator']:.0f} µs (as timed {cores['gateway_as_timed']:.0f} and "
              f"{cores['emulator_as_timed']:.0f} µs: {cores['gateway_timed_calls']:.1f} and "
              f"{cores['emulator_timed_calls']:.1f} timed calls per cycle at {cores['timer_cost']:.1f} µs each)")
        r = session(work / "session", args.seconds)
        print(f"parked session, {r['cycles']} cycles (late {r['late_cycles']}), gateway exit {r['gateway_returncode']}:")
        for name in ("gateway", "emulator"):
            f = r[name]
            print(f"  {name:8s} CPU {100 * f['cpu_share']:4.0f} % ({f['cpu_per_cycle_us']:6.0f} µs per cycle), "
                  f"{f['clock_reads_per_cycle']:5.1f} clock reads and {f['selects_per_cycle']:4.1f} selects per cycle")
            for k, v in f["by_caller"].items():
                print(f"      {v:5.1f}  {k}")
        (work / "start").mkdir()
        cfg = write_config(work / "start", "socketcan", slow=True)
        runs: dict[str, list[dict]] = {args.against: [], "this checkout": []}
        try:
            with checked_out(args.against) as base:
                for _ in range(3):
                    for label, root in ((args.against, base), ("this checkout", ROOT)):
                        runs[label].append(start_up(root, cfg, work / "usage.json"))
        except RevisionError as exc:
            print(f"guest_cost: {exc}", file=sys.stderr)
            return 2
    for label, rs in runs.items():
        print(f"start-up, {label:14s}: wall {min(x['wall_s'] for x in rs):.2f}–{max(x['wall_s'] for x in rs):.2f} s, "
              f"CPU {min(x['cpu_s'] for x in rs):.2f}–{max(x['cpu_s'] for x in rs):.2f} s, "
              f"peak memory {max(x['max_rss_mib'] for x in rs):.0f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
