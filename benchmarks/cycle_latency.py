"""Cycle lateness and frame-in to frame-out latency of the service across processes, beside a bare
python-can echo on the same transport in the same run.

    unshare --net python benchmarks/cycle_latency.py --interface udp_multicast --netns
    tests/crossproc/uml-lane python benchmarks/cycle_latency.py --interface socketcan --slow

Bare: a "pinger" process keeps a deadline loop at the cycle rate and sends 3 frames a cycle;
an "echo" process answers each frame at once. The echo's in-to-out latency (its send time minus
the received frame's timestamp) and the pinger's lateness are measured exactly as the gateway
measures its own. Then `lashgate emulate` and the service (3 axes, motion over UDP, armed) run
for the same time; their figures come from the service's own summary. Prints p50/p99/max and
the gateway-minus-echo difference. Figures only: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import can  # noqa: E402

from gateway.runners.realtime import percentiles  # noqa: E402

PING_ID, ECHO_ID = 0x181, 0x201


def role_echo(args) -> dict:
    bus = can.Bus(interface=args.interface, channel=args.channel)
    latency, end = [], time.monotonic() + args.seconds + 2.0
    try:
        while time.monotonic() < end:
            msg = bus.recv(timeout=0.1)
            if msg is None or msg.arbitration_id != PING_ID:
                continue
            bus.send(can.Message(arbitration_id=ECHO_ID, data=msg.data, is_extended_id=False))
            if msg.timestamp:
                latency.append(time.time() - msg.timestamp)
    finally:
        bus.shutdown()
    return {"latency": latency}


def role_pinger(args) -> dict:
    bus = can.Bus(interface=args.interface, channel=args.channel)
    period = 1.0 / args.hz
    lateness = []
    t0 = time.monotonic()
    next_tick = t0 + 0.5  # let the echo start listening
    try:
        while next_tick < t0 + 0.5 + args.seconds:
            while True:
                now = time.monotonic()
                if now >= next_tick:
                    break
                bus.recv(timeout=next_tick - now)  # replies drained while waiting, as the gateway does
            lateness.append(now - next_tick)
            for node in range(args.axes):
                bus.send(can.Message(arbitration_id=PING_ID, data=bytes([node]) * 8, is_extended_id=False))
            next_tick += period
    finally:
        bus.shutdown()
    return {"lateness": lateness}


def bare(args) -> dict:
    me = [sys.executable, __file__, "--interface", args.interface, "--seconds", str(args.seconds),
          "--hz", str(args.hz), "--channel", args.channel, "--axes", str(args.axes)]
    echo = subprocess.Popen(me + ["--role", "echo"], stdout=subprocess.PIPE, text=True)
    time.sleep(0.3 if not args.slow else 3.0)
    pinger = subprocess.run(me + ["--role", "pinger"], stdout=subprocess.PIPE, text=True, check=True)
    out, _ = echo.communicate(timeout=args.seconds + 30)
    return {"latency": json.loads(out)["latency"], "lateness": json.loads(pinger.stdout)["lateness"]}


def service(args, work: Path) -> dict:
    from tests.crossproc.driver import Sender, Session

    s = Session(work, args.interface, args.slow, log=False, axes=args.axes, cycle_hz=args.hz)
    try:
        s.wait_state({"parked"}, 60.0)
        sender = Sender(axes=args.axes)
        sender.start()
        time.sleep(1.0)
        s.command("arm")
        time.sleep(args.seconds)
        sender.stop()
        g = s.stop_gateway()
        s.stop_emulator()
    finally:
        s.kill_all()
    return g["summary"]


def row(name: str, p50: float, p99: float, mx: float) -> str:
    return f"{name:44s} p50 {p50 * 1e6:8.0f} µs   p99 {p99 * 1e6:8.0f} µs   max {mx * 1e6:8.0f} µs"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--interface", choices=("udp_multicast", "socketcan"), required=True)
    ap.add_argument("--channel", default=None)
    ap.add_argument("--netns", action="store_true", help="set up this private namespace's loopback first")
    ap.add_argument("--slow", action="store_true", help="200 Hz cycle (the UML guest)")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--hz", type=float, default=None)
    ap.add_argument("--axes", type=int, default=3, help="axes (copies of the front axis beyond 3)")
    ap.add_argument("--role", choices=("echo", "pinger"), default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    from tests.crossproc.driver import CHANNELS

    args.channel = args.channel or CHANNELS[args.interface]
    args.hz = args.hz or (200.0 if args.slow else 500.0)
    if args.role:
        print(json.dumps((role_echo if args.role == "echo" else role_pinger)(args)))
        return 0
    if args.netns:
        from gateway.runners.netns import prepare_loopback

        prepare_loopback()
    b = bare(args)
    with tempfile.TemporaryDirectory() as work:
        g = service(args, Path(work))
    echo50, echo99 = percentiles(b["latency"], 50, 99)
    late50, late99 = percentiles(b["lateness"], 50, 99)
    doc = {"transport": args.interface, "cycle_hz": args.hz, "seconds": args.seconds, "axes": args.axes,
           "bare_echo_latency": {"p50": echo50, "p99": echo99, "max": max(b["latency"], default=0.0),
                                 "samples": len(b["latency"])},
           "bare_loop_lateness": {"p50": late50, "p99": late99, "max": max(b["lateness"], default=0.0)},
           "gateway_latency": {"p50": g["latency_p50_s"], "p99": g["latency_p99_s"], "max": g["latency_max_s"]},
           "gateway_lateness": {"p50": g["lateness_p50_s"], "p99": g["lateness_p99_s"], "max": g["lateness_max_s"]},
           "gateway_late_cycles": g["late_cycles"], "gateway_cycles": g["cycles"],
           "gateway_cpu_per_cycle_s": g["cpu_per_cycle_s"], "gateway_cpu_share": g["cpu_per_cycle_s"] * args.hz,
           "machine_state": g["machine_state"]}
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{args.interface}, {args.axes} axes at {args.hz:g} Hz, {args.seconds:g} s each")
    for key, label in (("bare_echo_latency", "bare python-can echo: frame in to out"),
                       ("gateway_latency", "gateway: FEEDBACK in to COMMAND out"),
                       ("bare_loop_lateness", "bare python-can loop: cycle lateness"),
                       ("gateway_lateness", "gateway: cycle lateness")):
        d = doc[key]
        print(row(label, d["p50"], d["p99"], d["max"]))
    ge, be = doc["gateway_latency"], doc["bare_echo_latency"]
    print(f"the gateway adds {(ge['p50'] - be['p50']) * 1e6:.0f} µs at p50 and {(ge['p99'] - be['p99']) * 1e6:.0f} µs "
          f"at p99 over the bare echo; {doc['gateway_late_cycles']} of {doc['gateway_cycles']} cycles late; "
          f"CPU {doc['gateway_cpu_per_cycle_s'] * 1e6:.0f} µs per cycle = {doc['gateway_cpu_share']:.0%} of the period")
    return 0


if __name__ == "__main__":
    sys.exit(main())
