"""SYNC jitter with the gateway's loop sending SYNC against SocketCAN's broadcast manager (BCM).

    tests/crossproc/uml-lane python benchmarks/sync_jitter.py [--seconds 10] [--hz 200]

Needs SocketCAN (vcan0 up): here, the User-Mode Linux guest. For each way of sending SYNC
(`[bus] sync = "gateway"`, then `"kernel"`) it runs `lashgate emulate` and the service
(`lashgate run`, parked, holding) on vcan0 for the same time on the vcan lane's machine, while
this process records every SYNC with its kernel receive timestamp. It prints how far the SYNC
intervals stray from the period (p50, p99, max), the counters lost, and the gateway's own
figures (late cycles, lateness: for "kernel", from the SYNC on the bus to the cycle run), side by
side from one invocation. Figures only; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "crossproc"))

from driver import SyncListener, write_config  # noqa: E402  (the vcan lane's machine)


def measure(work: Path, sync: str, seconds: float, hz: float) -> dict:
    work.mkdir(parents=True, exist_ok=True)
    cfg = write_config(work, "socketcan", slow=True, cycle_hz=None, sync=sync)
    if hz != 200.0:
        cfg.write_text(cfg.read_text().replace("cycle_hz = 200.0", f"cycle_hz = {hz!r}"))
    py = [sys.executable, "-m", "gateway"]
    emulator = subprocess.Popen(py + ["emulate", "--config", str(cfg), "--json"], stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
    time.sleep(0.5)
    listener = SyncListener()
    listener.start()
    gateway = subprocess.run(py + ["run", "--config", str(cfg), "-d", str(seconds), "--json"],
                             capture_output=True, text=True)
    syncs = listener.stop()
    emulator.terminate()
    emulator.communicate(timeout=30)
    summary = json.loads(gateway.stdout) if gateway.stdout.strip() else {}
    period = 1.0 / hz
    stray = sorted(abs((b[0] - a[0]) - period) for a, b in zip(syncs, syncs[1:]))
    lost = sum((b[1] - a[1]) % 256 - 1 for a, b in zip(syncs, syncs[1:]))

    def pick(p: float) -> float:
        return stray[min(len(stray) - 1, int(p * len(stray)))] if stray else float("nan")

    return {"sync": sync, "returncode": gateway.returncode, "syncs": len(syncs), "lost": lost,
            "stray_p50_us": pick(0.5) * 1e6, "stray_p99_us": pick(0.99) * 1e6,
            "stray_max_us": (stray[-1] if stray else float("nan")) * 1e6,
            "gateway_late_cycles": summary.get("late_cycles"), "gateway_cycles": summary.get("cycles"),
            "gateway_lateness_p99_us": (summary.get("lateness_p99_s") or 0.0) * 1e6,
            "cpu_per_cycle_us": (summary.get("cpu_per_cycle_s") or 0.0) * 1e6,
            "kernel_syncs_missed": summary.get("kernel_syncs_missed")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="each run's length (s)")
    ap.add_argument("--hz", type=float, default=200.0, help="the cycle (Hz)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/lashgate-sync-jitter"))
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args()
    if not Path("/sys/class/net/vcan0").exists():
        print("sync_jitter: needs SocketCAN vcan0 (run it in the guest: tests/crossproc/uml-lane python "
              "benchmarks/sync_jitter.py)", file=sys.stderr)
        return 2
    rows = []
    for sync in ("gateway", "kernel"):
        print(f"sync = {sync!r}: {args.seconds:g} s at {args.hz:g} Hz ...", file=sys.stderr, flush=True)
        rows.append(measure(args.work / sync, sync, args.seconds, args.hz))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"SYNC on vcan0 at {args.hz:g} Hz, {args.seconds:g} s each (interval minus period, absolute)")
    print(f"{'sync':8s} {'SYNCs':>6s} {'lost':>5s} {'p50 µs':>8s} {'p99 µs':>9s} {'max µs':>9s} "
          f"{'late cycles':>12s} {'lateness p99 µs':>16s} {'CPU/cycle µs':>13s} {'rc':>3s}")
    for r in rows:
        print(f"{r['sync']:8s} {r['syncs']:6d} {r['lost']:5d} {r['stray_p50_us']:8.0f} {r['stray_p99_us']:9.0f} "
              f"{r['stray_max_us']:9.0f} {str(r['gateway_late_cycles']):>12s} {r['gateway_lateness_p99_us']:16.0f} "
              f"{r['cpu_per_cycle_us']:13.0f} {r['returncode']:3d}")
    g, k = rows
    if g["stray_p99_us"] and k["stray_p99_us"]:
        print(f"kernel / gateway: p99 {k['stray_p99_us'] / g['stray_p99_us']:.2f}x, "
              f"max {k['stray_max_us'] / g['stray_max_us']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
