"""Gateway throughput: the largest FEEDBACK rate the daemon's loop ingests with zero loss, beside
a bare python-can receive loop on the same transport, in the same run.

    unshare --net python benchmarks/throughput.py --interface udp_multicast --netns
    tests/crossproc/uml-lane python benchmarks/throughput.py --interface socketcan

A sender process sends FEEDBACK frames for the 3 axes of the default machine (each node's
alive counter advancing by one per frame) at a given rate, paced per millisecond, for
`--seconds`. The receiver is either a bare loop (bus.recv and a count) or the daemon's own
RealTimeRunner with the gateway core at 500 Hz (decode, alive check, watchdogs, SYNC out):
its loss is what its alive counters say it missed. Rates step up until both lose frames.
Prints per rate: sent, received, lost, and the largest lossless rate of each with their ratio.
Figures only; nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import can  # noqa: E402

CHANNELS = {"udp_multicast": "239.74.163.3", "socketcan": "vcan0"}
RATES = (2000, 5000, 9000, 12000, 16000, 20000, 25000)


def role_send(args) -> dict:
    from gateway.config import load_preset
    from gateway.protocol import DriveFeedback, DriveState
    from gateway.fieldbus.codec import codec_for

    codec = codec_for(load_preset("motion-base-3dof"))
    bus = can.Bus(interface=args.interface, channel=args.channel)
    frames = [[codec.encode(DriveFeedback(n, 0.001 * a, 0.0, DriveState.DISABLED, False, False, a))
               for a in range(256)] for n in (1, 2, 3)]
    sent = errors = 0
    t0 = time.monotonic() + 0.5
    while time.monotonic() < t0:
        pass
    end = t0 + args.seconds
    while True:
        now = time.monotonic()
        if now >= end:
            break
        due = int((now - t0) * args.rate)
        while sent < due:
            try:
                bus.send(frames[sent % 3][(sent // 3) % 256])
            except can.CanError:
                errors += 1
            sent += 1
        time.sleep(0.0005)
    bus.shutdown()
    return {"sent": sent, "errors": errors}


IDLE = 1.5  # s without a frame, after the first, that ends a receiver
NOTHING = 60.0  # s a receiver waits for the first frame


def ready() -> None:
    print("ready", flush=True)  # the bus is open: the harness starts the sender now


def role_bare(args) -> dict:
    bus = can.Bus(interface=args.interface, channel=args.channel)
    ready()
    got, start, last = 0, time.monotonic(), None
    while True:
        now = time.monotonic()
        if (last is None and now - start > NOTHING) or (last is not None and now - last > IDLE):
            break
        if bus.recv(timeout=0.05) is not None:
            got += 1
            last = time.monotonic()
    bus.shutdown()
    return {"received": got}


def role_gateway(args) -> dict:
    import dataclasses
    import threading

    from gateway.config import load_preset
    from gateway.core import GatewayCore
    from gateway.motion import MotionCue
    from gateway.runners.realtime import RealTimeRunner

    cfg = load_preset("motion-base-3dof")
    cfg = dataclasses.replace(cfg, bus=dataclasses.replace(cfg.bus, interface=args.interface, channel=args.channel))
    bus = can.Bus(interface=args.interface, channel=args.channel)
    gw = GatewayCore(cfg, MotionCue(cfg))
    runner = RealTimeRunner(gw, bus, 1.0 / cfg.cycle_hz)
    stop = threading.Event()
    seen = {"frames": 0, "t": 0.0}

    def idle(t: float) -> None:  # ends IDLE s after the last FEEDBACK, as the bare loop does
        n = sum(a.stats.feedback for a in gw.axes.values())
        if n != seen["frames"]:
            seen["frames"], seen["t"] = n, t
        elif (seen["frames"] and t - seen["t"] > IDLE) or (not seen["frames"] and t > NOTHING):
            stop.set()
    ready()
    runner.run(None, stop, idle)
    bus.shutdown()
    axes = gw.axes.values()
    return {"received": sum(a.stats.feedback for a in axes),
            "lost_by_alive": sum(a.stats.feedback_lost for a in axes), "frames_in": gw.port.frames_in,
            "late_cycles": runner.stats.late_ticks + runner.stats.skipped_ticks}


def one(args, receiver: str, rate: int) -> dict:
    me = [sys.executable, __file__, "--interface", args.interface, "--channel", args.channel,
          "--seconds", str(args.seconds), "--rate", str(rate)]
    rx = subprocess.Popen(me + ["--role", receiver], stdout=subprocess.PIPE, text=True)
    if rx.stdout.readline().strip() != "ready":
        raise RuntimeError(f"the {receiver} receiver did not start")
    tx = subprocess.run(me + ["--role", "send"], stdout=subprocess.PIPE, text=True, check=True)
    out, _ = rx.communicate(timeout=args.seconds + 120)
    r, s = json.loads(out), json.loads(tx.stdout)
    lost = s["sent"] - r["received"]
    return {"receiver": receiver, "rate": rate, "sent": s["sent"], "received": r["received"], "lost": lost,
            **{k: v for k, v in r.items() if k != "received"}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interface", choices=sorted(CHANNELS), required=True)
    ap.add_argument("--channel", default=None)
    ap.add_argument("--netns", action="store_true", help="set up this private namespace's loopback first")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--rate", type=int, default=0)
    ap.add_argument("--rates", default=",".join(map(str, RATES)))
    ap.add_argument("--role", choices=("send", "bare", "gateway"), default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    args.channel = args.channel or CHANNELS[args.interface]
    if args.role:
        print(json.dumps({"send": role_send, "bare": role_bare, "gateway": role_gateway}[args.role](args)))
        return 0
    if args.netns:
        from gateway.runners.netns import prepare_loopback

        prepare_loopback()
    rows, best = [], {"bare": 0, "gateway": 0}
    for rate in map(int, args.rates.split(",")):
        for receiver in ("bare", "gateway"):
            row = one(args, receiver, rate)
            rows.append(row)
            if row["lost"] <= 0:
                best[receiver] = max(best[receiver], rate)
            print(f"{receiver:8s} {rate:6d} frames/s: sent {row['sent']:7d}, received {row['received']:7d}, "
                  f"lost {row['lost']:6d}" + (f", lost by alive {row['lost_by_alive']}, late cycles "
                                              f"{row['late_cycles']}" if receiver == "gateway" else ""),
                  file=sys.stderr, flush=True)
        if all(r["lost"] > 0 for r in rows[-2:]):
            break
    doc = {"interface": args.interface, "seconds_per_rate": args.seconds, "rows": rows,
           "largest_lossless": best,
           "ratio": best["gateway"] / best["bare"] if best["bare"] else None}
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"largest rate without loss: bare python-can loop {best['bare']} frames/s, gateway {best['gateway']} "
              f"frames/s (ratio {doc['ratio'] if doc['ratio'] is None else round(doc['ratio'], 2)}; goal >= 9000 "
              f"and >= 0.8)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
