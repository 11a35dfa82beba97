"""Cycle lateness, frame-in to frame-out latency and CPU of the service across processes, beside a
bare python-can twin of its loop on the same transport and frames in the same run.

    unshare --net python benchmarks/cycle_latency.py --interface udp_multicast --netns [--realtime]
    tests/crossproc/uml-lane python benchmarks/cycle_latency.py --interface socketcan --slow

Bare: a twin of the gateway's loop with nothing of the gateway in it. A "drives" process
answers each SYNC with the frames the machine's drives send (FEEDBACK, and LOAD_FEEDBACK where
the configuration has load encoders); a "loop" process keeps a deadline loop at the cycle rate,
sends the SYNC at each deadline and answers each axis's frames with a COMMAND at once. Its
in-to-out latency (the send time minus the timestamp of the frame that completed the axis), its
lateness and its CPU time are measured exactly as the gateway measures its own, on the same frames
per cycle. Then `lashgate emulate` and the service (motion over UDP, armed) run for the same time;
their figures come from the service's own summary. Prints p50/p99/max, the gateway-minus-twin
difference, and the CPU the gateway spends beyond the twin per axis-cycle (its own work: the
transport's cost is in both). --realtime runs both with the same real-time set-up, `[realtime]`
(SCHED_FIFO 80, memory locked, the garbage collector quiet), which the service, the emulator and
the twin's two processes apply (root or CAP_SYS_NICE and CAP_IPC_LOCK). The service and the emulator
run the installed compiled build where it is this checkout's, else the checkout's sources (the
first line says which; tests/crossproc/driver.py). Figures only: nothing here asserts a time.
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

from gateway.fieldbus.codec import codec_for  # noqa: E402
from gateway.runners.realtime import percentiles  # noqa: E402

REALTIME = 'priority = 80\nlock_memory = true\ngc = "quiet"\n'  # the [realtime] table of --realtime


def machine(args):
    """The service's configuration, as Session writes it: the twin takes from it its frames (IDs and
    lengths from the codec of its drives) and, with --realtime, its real-time set-up."""
    from gateway.config import load_config
    from tests.crossproc.driver import write_config

    with tempfile.TemporaryDirectory() as work:
        return load_config(write_config(Path(work), args.interface, args.slow, args.axes, args.hz,
                                        realtime=REALTIME if args.realtime else ""))


def frame(codec, kind: str, node: int = 0) -> can.Message:
    """A frame of this kind for this node, of the protocol's ID and length (its payload does not matter)."""
    frame_id = codec.frame_id(kind, node)
    return can.Message(arbitration_id=frame_id, data=bytes(codec.frame_lengths()[frame_id]), is_extended_id=False)


def feedback_kinds(cfg) -> tuple[str, ...]:
    """The frames each drive answers a SYNC with."""
    has_load = all(a.encoder.has_load_encoder for a in cfg.axes.values())
    return ("FEEDBACK", "LOAD_FEEDBACK") if has_load else ("FEEDBACK",)


def role_drives(args, cfg, pacer) -> dict:
    """The drives' side: each SYNC answered at once with every axis's frames."""
    bus = can.Bus(interface=args.interface, channel=args.channel)
    codec = codec_for(cfg)
    sync_id = frame(codec, "SYNC").arbitration_id
    replies = [frame(codec, kind, a.node) for a in cfg.axes.values() for kind in feedback_kinds(cfg)]
    end = time.monotonic() + args.seconds + 2.0
    try:
        while time.monotonic() < end:
            msg = bus.recv(timeout=0.1)
            if msg is not None and msg.arbitration_id == sync_id:
                for reply in replies:
                    bus.send(reply)
                if pacer is not None:
                    pacer.after_cycle()
    finally:
        bus.shutdown()
    return {}


def role_loop(args, cfg, pacer) -> dict:
    """The gateway's side: SYNC at each deadline, each axis answered with a COMMAND once its frames
    of the cycle are in; latency, lateness and CPU as the gateway measures them."""
    bus = can.Bus(interface=args.interface, channel=args.channel)
    period = 1.0 / args.hz
    lateness, latency = [], []
    codec = codec_for(cfg)
    sync = frame(codec, "SYNC")
    kinds = feedback_kinds(cfg)
    commands = {a.node: frame(codec, "COMMAND", a.node) for a in cfg.axes.values()}
    axis_of = {frame(codec, kind, node).arbitration_id: node for node in commands for kind in kinds}
    heard = dict.fromkeys(commands, 0)
    t0 = time.monotonic()
    next_tick = t0 + 0.5  # let the drives start listening
    cpu0 = cycles = None
    try:
        while next_tick < t0 + 0.5 + args.seconds:
            while True:
                now = time.monotonic()
                if now >= next_tick:
                    break
                msg = bus.recv(timeout=next_tick - now)  # frames taken while waiting, as the gateway does
                node = axis_of.get(msg.arbitration_id) if msg is not None else None
                if node is not None:
                    heard[node] += 1
                    if heard[node] == len(kinds):
                        bus.send(commands[node])
                        if msg.timestamp:
                            latency.append(time.time() - msg.timestamp)
            if cpu0 is None:
                cpu0, cycles = time.process_time(), 0
            lateness.append(now - next_tick)
            bus.send(sync)
            heard = dict.fromkeys(commands, 0)
            cycles += 1
            if pacer is not None:  # as the service's lifecycle does after each cycle's frames
                pacer.after_cycle()
            next_tick += period
        cpu = time.process_time() - cpu0
    finally:
        bus.shutdown()
    return {"lateness": lateness, "latency": latency, "cpu_per_cycle": cpu / max(1, cycles - 1)}


def bare(args) -> dict:
    me = [sys.executable, __file__, "--interface", args.interface, "--seconds", str(args.seconds),
          "--hz", str(args.hz), "--channel", args.channel, "--axes", str(args.axes)] + (
              ["--realtime"] if args.realtime else [])
    drives = subprocess.Popen(me + ["--role", "drives"], stdout=subprocess.PIPE, text=True)
    time.sleep(0.3 if not args.slow else 3.0)
    loop = subprocess.run(me + ["--role", "loop"], stdout=subprocess.PIPE, text=True, check=True)
    drives.communicate(timeout=args.seconds + 30)
    return json.loads(loop.stdout)


def service(args, work: Path) -> dict:
    from tests.crossproc.driver import Sender, Session

    s = Session(work, args.interface, args.slow, log=False, axes=args.axes, cycle_hz=args.hz,
                realtime=REALTIME if args.realtime else "")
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
    ap.add_argument("--role", choices=("drives", "loop"), default=None, help=argparse.SUPPRESS)
    ap.add_argument("--realtime", action="store_true",
                    help="both sides with the real-time set-up (SCHED_FIFO 80, memory locked, collector quiet)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    from tests.crossproc.driver import CHANNELS, LASHGATE_IS

    args.channel = args.channel or CHANNELS[args.interface]
    args.hz = args.hz or (200.0 if args.slow else 500.0)
    if args.role:
        from gateway.runners.rt_setup import realtime_setup

        cfg = machine(args)
        with realtime_setup(cfg) as (_, pacer):  # the service's own set-up ([realtime]), or none
            print(json.dumps((role_drives if args.role == "drives" else role_loop)(args, cfg, pacer)))
        return 0
    if args.netns:
        from gateway.runners.netns import prepare_loopback

        prepare_loopback()
    b = bare(args)
    with tempfile.TemporaryDirectory() as work:
        g = service(args, Path(work))
    bare50, bare99 = percentiles(b["latency"], 50, 99)
    late50, late99 = percentiles(b["lateness"], 50, 99)
    cpu_beyond = g["cpu_per_cycle_s"] - b["cpu_per_cycle"]
    doc = {"transport": args.interface, "cycle_hz": args.hz, "seconds": args.seconds, "axes": args.axes,
           "realtime": g.get("realtime") if args.realtime else None,
           "frames_per_axis": len(feedback_kinds(machine(args))),
           "bare_latency": {"p50": bare50, "p99": bare99, "max": max(b["latency"], default=0.0),
                            "samples": len(b["latency"])},
           "bare_lateness": {"p50": late50, "p99": late99, "max": max(b["lateness"], default=0.0)},
           "bare_cpu_per_cycle_s": b["cpu_per_cycle"],
           "gateway_latency": {"p50": g["latency_p50_s"], "p99": g["latency_p99_s"], "max": g["latency_max_s"]},
           "gateway_lateness": {"p50": g["lateness_p50_s"], "p99": g["lateness_p99_s"], "max": g["lateness_max_s"]},
           "gateway_late_cycles": g["late_cycles"], "gateway_cycles": g["cycles"],
           "gateway_cpu_per_cycle_s": g["cpu_per_cycle_s"], "gateway_cpu_share": g["cpu_per_cycle_s"] * args.hz,
           "gateway_cpu_beyond_bare_per_axis_cycle_s": cpu_beyond / args.axes,
           "machine_state": g["machine_state"], "lashgate": LASHGATE_IS}
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{args.interface}, {args.axes} axes at {args.hz:g} Hz, {args.seconds:g} s each"
          + (f"; real-time set-up: {doc['realtime']}" if args.realtime else "") + f"; the service runs {LASHGATE_IS}")
    for key, label in (("bare_latency", "bare python-can twin: frame in to out"),
                       ("gateway_latency", "gateway: FEEDBACK in to COMMAND out"),
                       ("bare_lateness", "bare python-can twin: cycle lateness"),
                       ("gateway_lateness", "gateway: cycle lateness")):
        d = doc[key]
        print(row(label, d["p50"], d["p99"], d["max"]))
    ge, be = doc["gateway_latency"], doc["bare_latency"]
    print(f"the gateway adds {(ge['p50'] - be['p50']) * 1e6:.0f} µs at p50 and {(ge['p99'] - be['p99']) * 1e6:.0f} µs "
          f"at p99 over the bare twin; {doc['gateway_late_cycles']} of {doc['gateway_cycles']} cycles late")
    print(f"CPU per cycle: gateway {doc['gateway_cpu_per_cycle_s'] * 1e6:.0f} µs ({doc['gateway_cpu_share']:.0%} of "
          f"the period), bare twin {doc['bare_cpu_per_cycle_s'] * 1e6:.0f} µs on the same frames; the gateway's own "
          f"work {doc['gateway_cpu_beyond_bare_per_axis_cycle_s'] * 1e6:.0f} µs per axis-cycle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
