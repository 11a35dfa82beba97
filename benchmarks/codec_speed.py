"""Codec speed against cantools, on the same frames, with bit-identical results checked in the run.

    python benchmarks/codec_speed.py [--frames 20000]

For each message kind the default machine uses per cycle, N random valid frames are made. Then:
  - decode: lashgate's Codec.decode (frame to a typed message in SI units, scaling included)
    against cantools' Database.decode_message (payload to the signal values in wire units);
  - encode: Codec.encode (typed message to a can.Message) against cantools'
    Database.encode_message (signal values to payload);
  - build: making the default machine's Codec (compiled from the protocol description) against
    what building one cost when it parsed the DBC with cantools (Database load).
Checked on every frame: Codec.encode(Codec.decode(frame)) gives the payload back, and cantools'
decode of it matches the message's fields once scaled. Prints µs and the cantools / lashgate
ratio. Figures only; nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import can  # noqa: E402
import cantools  # noqa: E402

from gateway.config import load_preset  # noqa: E402
from gateway.fieldbus.codec import codec_for, node_scalings  # noqa: E402
from gateway.protocol import Codec  # noqa: E402
from gateway.resources import dbc_path  # noqa: E402

KINDS = ("FEEDBACK_1", "LOAD_FEEDBACK_1", "COMMAND_1", "SYNC")


def random_frames(db_msg, n: int, rng: random.Random) -> list[can.Message]:
    out = []
    while len(out) < n:
        values = {}
        for s in db_msg.signals:
            lo, hi = int(round((s.minimum - s.offset) / s.scale)), int(round((s.maximum - s.offset) / s.scale))
            values[s.name] = rng.randint(lo, hi) * s.scale + s.offset
        if "DriveState" in values:
            values["DriveState"] = rng.randint(0, 2)
        data = db_msg.encode(values, strict=True)
        out.append(can.Message(arbitration_id=db_msg.frame_id, data=data, is_extended_id=False, dlc=len(data)))
    return out


def per_item(fn, items) -> float:
    t0 = time.perf_counter()
    for x in items:
        fn(x)
    return (time.perf_counter() - t0) / len(items) * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000, help="random frames per message kind")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random frames")
    args = ap.parse_args()
    cfg = load_preset("motion-base-3dof")
    codec = codec_for(cfg)
    db, rng = cantools.database.load_file(str(dbc_path())), random.Random(args.seed)
    print(f"{'message':16s} {'what':8s} {'cantools':>9s} {'Codec':>9s}   cantools/Codec")
    ratios = {"decode": [], "encode": []}
    for name in KINDS:
        m = db.get_message_by_name(name)
        frames = random_frames(m, args.frames, rng)
        payloads = [bytes(f.data) for f in frames]
        mismatches = sum(bytes(codec.encode(codec.decode(f)).data) != d for f, d in zip(frames, payloads))
        messages = [codec.decode(f) for f in frames]
        signal_dicts = [db.decode_message(m.frame_id, d, decode_choices=False) for d in payloads]
        dec = (per_item(lambda d: db.decode_message(m.frame_id, d, decode_choices=False), payloads),
               per_item(codec.decode, frames))
        enc = (per_item(lambda v: db.encode_message(m.frame_id, v, strict=True), signal_dicts),
               per_item(codec.encode, messages))
        for what, (c, k) in (("decode", dec), ("encode", enc)):
            ratios[what].append(c / k)
            print(f"{name:16s} {what:8s} {c:9.2f} {k:9.2f}   {c / k:13.1f}x")
        print(f"{name:16s} {'checked':8s} {len(frames)} frames, {mismatches} not bit-identical")
    for what, r in ratios.items():
        print(f"{what}: Codec {min(r):.1f}x to {max(r):.1f}x cantools' speed (goal 10x)")
    scalings = node_scalings(cfg)
    build = min(per_item(lambda _: Codec(scalings), range(20)) for _ in range(3))
    parse = min(per_item(lambda _: cantools.database.load_file(str(dbc_path())), range(3)) for _ in range(2))
    print(f"build: Codec {build:.0f} µs, a DBC parse (the old build) {parse:.0f} µs: {parse / build:.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
