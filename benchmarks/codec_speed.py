"""Codec speed against cantools, on the same frames, with bit-identical results checked in the run.

    python benchmarks/codec_speed.py [--frames 20000]

For each message kind the default machine uses per cycle, N random valid frames are made. Then:
  - decode: lashgate's Codec.decode (frame to a typed message in SI units) and its bit layout
    alone (payload to the signal values), against cantools' Database.decode_message (payload to
    the signal values);
  - encode: Codec.encode (typed message to a can.Message) and the layout alone (signal values to
    payload), against cantools' Database.encode_message (signal values to payload).
Checked on every frame: the layout's values equal cantools' decode, cantools' encode of them
gives the frame's payload back, and so do the layout and Codec.encode(Codec.decode(frame)).
Prints µs per frame and the cantools / lashgate ratio. Figures only; nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import can  # noqa: E402

from gateway.config import load_preset  # noqa: E402
from gateway.protocol.scaling import codec_for  # noqa: E402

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


def per_frame(fn, items) -> float:
    t0 = time.perf_counter()
    for x in items:
        fn(x)
    return (time.perf_counter() - t0) / len(items) * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    codec = codec_for(load_preset("motion-base-3dof"))
    db, rng = codec.db, random.Random(args.seed)
    print(f"{'message':16s} {'what':8s} {'cantools':>9s} {'Codec':>9s} {'layout':>9s}   cantools/Codec  cantools/layout")
    worst = {"decode": [], "encode": []}
    for name in KINDS:
        m = db.get_message_by_name(name)
        layout = codec._by_kind[codec.identify(m.frame_id)]
        frames = random_frames(m, args.frames, rng)
        payloads = [bytes(f.data) for f in frames]
        # bit-identical, every frame
        mismatches = 0
        for f, data in zip(frames, payloads):
            ref = db.decode_message(m.frame_id, data, decode_choices=False)
            mine = dict(zip(layout.names, layout.unpack(data)))
            if mine != ref or db.encode_message(m.frame_id, ref, strict=True) != data \
                    or layout.pack(layout.unpack(data)) != data or bytes(codec.encode(codec.decode(f)).data) != data:
                mismatches += 1
        messages = [codec.decode(f) for f in frames]
        signal_dicts = [db.decode_message(m.frame_id, d, decode_choices=False) for d in payloads]
        tuples = [layout.unpack(d) for d in payloads]
        dec = (per_frame(lambda d: db.decode_message(m.frame_id, d, decode_choices=False), payloads),
               per_frame(codec.decode, frames), per_frame(layout.unpack, payloads))
        enc = (per_frame(lambda v: db.encode_message(m.frame_id, v, strict=True), signal_dicts),
               per_frame(codec.encode, messages), per_frame(layout.pack, tuples))
        for what, (c, k, lay) in (("decode", dec), ("encode", enc)):
            worst[what].append((c / k, c / lay))
            print(f"{name:16s} {what:8s} {c:9.2f} {k:9.2f} {lay:9.2f}   {c / k:13.1f}x  {c / lay:14.1f}x")
        print(f"{name:16s} {'checked':8s} {len(frames)} frames, {mismatches} not bit-identical")
    for what, ratios in worst.items():
        print(f"{what}: Codec {min(r[0] for r in ratios):.1f}x to {max(r[0] for r in ratios):.1f}x cantools' speed, "
              f"layout {min(r[1] for r in ratios):.1f}x to {max(r[1] for r in ratios):.1f}x (goal 10x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
