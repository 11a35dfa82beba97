"""Soak: the service and the emulator as separate processes, 3 axes in real time, for an hour.

    unshare --net python benchmarks/soak.py --netns [--minutes 60] [--every 60] [--json]

Runs `lashgate emulate` and `lashgate run` (the service, motion over UDP at 60 Hz, armed) on
udp_multicast inside the private network namespace it is started in. Every `--every` seconds it
samples both processes' resident memory (/proc/PID/status VmRSS) and the service's status
(machine state, late cycles, missed cycles, alive-counter gaps, bus errors), printing one line.
At the end it prints memory over time, late cycles and frames lost (feedback alive gaps and
missed cycles seen by the gateway, command alive gaps seen by the drives). The goal is none lost.
Not part of CI: it takes an hour. Figures only; nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def sample(session, t0: float) -> dict:
    st = session.status() or {}
    axes = st.get("axes", {})
    timing = st.get("timing", {})
    return {"t": round(time.monotonic() - t0, 1),
            "gateway_rss_kib": rss_kib(session.gateway.pid), "emulator_rss_kib": rss_kib(session.emulator.pid),
            "state": st.get("state"), "cycles": timing.get("cycles"), "late_cycles": timing.get("late_cycles"),
            "missed_cycles": sum(a["missed_cycles"] for a in axes.values()),
            "alive_gaps": sum(a["alive_gaps"] for a in axes.values()),
            "latency_p99_s": timing.get("latency_p99_s"),
            "faults": {n: a["fault"] for n, a in axes.items() if a.get("fault")},
            "reason": st.get("reason"), "events": st.get("events", []),
            "bus": st.get("bus", {})}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--every", type=float, default=60.0, help="seconds between samples")
    ap.add_argument("--netns", action="store_true", help="set up this private namespace's loopback first")
    ap.add_argument("--json", action="store_true", help="print the samples and totals as one JSON document")
    args = ap.parse_args()
    from gateway.runners.netns import prepare_loopback
    from tests.crossproc.driver import Sender, Session

    if args.netns:
        prepare_loopback()
    samples: list[dict] = []
    with tempfile.TemporaryDirectory() as work:
        s = Session(Path(work), "udp_multicast", slow=False, log=False)
        try:
            if s.wait_state({"parked"}, 60.0) is None:
                print("soak: the service did not park within 60 s", file=sys.stderr)
                return 1
            sender = Sender()
            sender.start()
            time.sleep(1.0)
            s.command("arm")
            t0 = time.monotonic()
            end = t0 + args.minutes * 60.0
            while True:
                samples.append(sample(s, t0))
                x = samples[-1]
                print(f"soak t={x['t']:7.0f} s  {x['state']}  gateway {x['gateway_rss_kib'] / 1024:6.1f} MiB  "
                      f"emulator {x['emulator_rss_kib'] / 1024:6.1f} MiB  cycles {x['cycles']}  "
                      f"late {x['late_cycles']}  missed {x['missed_cycles']}  alive gaps {x['alive_gaps']}",
                      file=sys.stderr, flush=True)
                if time.monotonic() >= end or x["state"] not in ("running", "parking", "parked"):
                    if x["state"] not in ("running", "parking", "parked"):
                        print(f"soak: the machine left running: {x['reason']}; {x['faults']}", file=sys.stderr)
                    break
                time.sleep(min(args.every, max(0.0, end - time.monotonic())))
            sender.stop()
            gateway = s.stop_gateway()
            emulator = s.stop_emulator()
        finally:
            s.kill_all()
    g, e = gateway.get("summary") or {}, emulator.get("summary") or {}
    first, last = samples[0], samples[-1]
    totals = {
        "minutes": args.minutes, "samples": len(samples), "final_state": last["state"],
        "faults": last["faults"], "reason": last["reason"],
        "gateway_rss_mib": {"first": first["gateway_rss_kib"] / 1024, "last": last["gateway_rss_kib"] / 1024,
                            "max": max(x["gateway_rss_kib"] for x in samples) / 1024},
        "emulator_rss_mib": {"first": first["emulator_rss_kib"] / 1024, "last": last["emulator_rss_kib"] / 1024,
                             "max": max(x["emulator_rss_kib"] for x in samples) / 1024},
        "gateway_cycles": g.get("cycles"), "gateway_late_cycles": g.get("late_cycles"),
        "feedback_alive_gaps": sum(a["feedback_alive_gaps"] for a in g.get("axes", {}).values()),
        "missed_cycles": sum(a["missed_cycles"] for a in g.get("axes", {}).values()),
        "command_alive_gaps": sum(d.get("command_alive_gaps", 0) for d in e.get("drives", {}).values()),
        "emulator_late_ticks": e.get("late"), "latency_p99_s": g.get("latency_p99_s"),
        "latency_max_s": g.get("latency_max_s"), "gateway_exit": gateway["returncode"],
        "emulator_exit": emulator["returncode"], "bus": g.get("bus"),
    }
    if args.json:
        print(json.dumps({"samples": samples, "totals": totals}, indent=2))
    else:
        print(json.dumps(totals, indent=2))
        lost = totals["feedback_alive_gaps"] + totals["missed_cycles"] + totals["command_alive_gaps"]
        print(f"memory: gateway {totals['gateway_rss_mib']['first']:.1f} -> {totals['gateway_rss_mib']['last']:.1f} MiB, "
              f"emulator {totals['emulator_rss_mib']['first']:.1f} -> {totals['emulator_rss_mib']['last']:.1f} MiB; "
              f"late cycles {totals['gateway_late_cycles']} of {totals['gateway_cycles']}; frames lost {lost}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
