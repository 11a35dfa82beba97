"""How long a host may hold the gateway or the drives up before a watchdog faults, and with what
reason: the margin the watchdogs leave a busy host, on a machine's own configuration.

    python benchmarks/host_holdups.py [--preset motion-base-3dof] [--json]

The machine runs in lock-step (gateway and emulator cores) following its cue; at 1.5 s (plus a
phase of the cycle) one core is held up: it neither ticks nor reads the bus, and what arrived
meanwhile is handed over with its arrival times once it runs again (tests/harness.HeldUp). For
each hold-up length and side, the outcome over several phases: no fault, or the faults' reasons.
A hold-up the watchdogs should catch is caught as silence (or by the drives' command watchdog),
never as a jumping or disagreeing encoder. Figures only; nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from gateway.axis import AxisState  # noqa: E402
from gateway.config import ConfigError, load_preset  # noqa: E402
from gateway.monitoring.metrics import reason_kind  # noqa: E402  (faults counted by kind, as the metrics do)
from harness import Machine  # noqa: E402

LENGTHS_MS = (2, 5, 10, 14, 16, 18, 20, 22, 30, 45, 60, 120)
PHASES = (0.01, 0.25, 0.5, 0.75, 0.99)  # of the cycle, where the hold-up starts


def outcome(cfg, side: str, start: float, length: float) -> list[str]:
    m = Machine(cfg, **{f"{side}_held_up": (start, length)})
    m.gateway.enable(0.0)
    m.run(start + length + 1.0)
    return sorted({reason_kind(a.fault_reason) for a in m.gateway.axes.values()
                   if a.state == AxisState.FAULT and a.fault_reason})


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="motion-base-3dof")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    try:
        cfg = load_preset(args.preset)
    except ConfigError as exc:
        print(exc, file=sys.stderr)
        return 2
    period = 1.0 / cfg.cycle_hz
    wd = next(iter(cfg.axes.values())).watchdog
    command_timeout = next(iter(cfg.axes.values())).drive.command_timeout
    doc = {"preset": args.preset, "cycle_s": period, "feedback_timeout_s": wd.feedback_timeout,
           "command_timeout_s": command_timeout, "sides": {}}
    for side in ("gateway", "emulator"):
        rows = []
        for ms in LENGTHS_MS:
            reasons: Counter = Counter()
            faulted = 0
            for phase in PHASES:
                print(f"{side} held up {ms} ms at {phase:g} of a cycle", file=sys.stderr, flush=True)
                found = outcome(cfg, side, 1.5 + phase * period, ms * 1e-3)
                faulted += bool(found)
                reasons.update(found)
            rows.append({"hold_up_s": ms * 1e-3, "phases": len(PHASES), "faulted": faulted, "reasons": dict(reasons)})
        longest = 0.0  # the longest hold-up below the shortest that faulted at some phase
        for r in rows:
            if r["faulted"]:
                break
            longest = r["hold_up_s"]
        doc["sides"][side] = {"rows": rows, "longest_tolerated_s": longest}
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{args.preset}: {cfg.cycle_hz:g} Hz cycle, watchdog.feedback_timeout {wd.feedback_timeout * 1e3:g} ms, "
          f"drive.command_timeout {command_timeout * 1e3:g} ms; {len(PHASES)} phases of the cycle per row")
    for side, s in doc["sides"].items():
        print(f"\n{side} held up:")
        for r in s["rows"]:
            what = ", ".join(f"{k} ({n})" for k, n in sorted(r["reasons"].items())) or "no fault"
            print(f"  {r['hold_up_s'] * 1e3:5.0f} ms: {r['faulted']}/{r['phases']} faulted: {what}")
        short = round((wd.feedback_timeout - s["longest_tolerated_s"]) / period, 3)
        print(f"  longest hold-up no phase faulted at: {s['longest_tolerated_s'] * 1e3:g} ms "
              f"(the feedback timeout less {short:g} cycle{'' if short == 1 else 's'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
