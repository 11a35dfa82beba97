"""Fuzz the running cores: random CAN frames onto the bus and random UDP datagrams into the
motion input of the supervised gateway, while it runs the default 3-axis machine against the
emulator in lock-step with motion coming in and the machine armed.

    python tests/fuzz_cores.py [--frames 100000] [--datagrams 100000] [--seed 1] [--json]

Each cycle a batch of random frames goes onto the simulated bus (both cores receive them) and a
batch of random datagrams into the input, beside the valid 60 Hz motion stream. Checked:
no exception escapes either core; every COMMAND the gateway sends is within its axis' torque
limit; every fuzz frame reaches the gateway's port and every definitely bad one (an ID outside
the protocol, a protocol ID with the wrong length, an extended, remote or error frame) is
counted as bad or foreign; every datagram is either taken or counted under a drop reason. When
the fuzz faults the machine (a random FEEDBACK is a wild encoder jump), it is reset and
re-armed, so the run keeps exercising the running state. tests/test_fuzz.py runs it small and
seeded in CI; the 100,000 run is for the closing note.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import struct
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import can  # noqa: E402

from gateway.config import load_preset  # noqa: E402
from gateway.motion.setpoints import MAGIC, encode_native  # noqa: E402
from gateway.protocol import TorqueCommand  # noqa: E402
from harness import Machine  # noqa: E402

BUS = -1  # the fuzz is no core: its frames reach every core


class Generator:
    """Random frames and datagrams, a mix of plausible and hostile."""

    def __init__(self, codec, seed: int, hostile: bool = True):
        self.hostile = hostile  # False: only frames and datagrams that must be refused
        self.rng = random.Random(seed)
        self.codec = codec
        self.protocol = codec.frame_lengths()  # id -> DLC
        self.ids = sorted(self.protocol)

    def frame(self) -> tuple[can.Message, bool]:
        """A frame and whether it is bad by construction."""
        r, rng = self.rng.random(), self.rng
        if not self.hostile:
            r = 0.35 + 0.65 * r
        if r < 0.35:  # a protocol ID with the right length and random bits
            fid = rng.choice(self.ids)
            return can.Message(arbitration_id=fid, data=rng.randbytes(self.protocol[fid]), is_extended_id=False), False
        if r < 0.6:  # a protocol ID with the wrong length
            fid = rng.choice(self.ids)
            n = rng.choice([k for k in range(9) if k != self.protocol[fid]])
            return can.Message(arbitration_id=fid, data=rng.randbytes(n), is_extended_id=False), True
        if r < 0.8:  # any 11-bit ID (outside the protocol when only refusals are wanted)
            fid = rng.randrange(0x800)
            while not self.hostile and fid in self.protocol:
                fid = rng.randrange(0x800)
            data = rng.randbytes(rng.randrange(9))
            bad = fid not in self.protocol or not self._configured(fid) or len(data) != self.protocol[fid]
            return can.Message(arbitration_id=fid, data=data, is_extended_id=False), bad
        if r < 0.9:  # extended IDs
            return can.Message(arbitration_id=rng.randrange(1 << 29), data=rng.randbytes(rng.randrange(9)),
                               is_extended_id=True), True
        fid = rng.choice(self.ids)  # remote and error frames on protocol IDs
        if rng.random() < 0.5:
            return can.Message(arbitration_id=fid, is_remote_frame=True, dlc=self.protocol[fid], is_extended_id=False), True
        return can.Message(arbitration_id=fid, is_error_frame=True, data=rng.randbytes(8), is_extended_id=False), True

    def _configured(self, fid: int) -> bool:
        ident = self.codec.identify(fid)
        return ident is not None and (ident[1] == 0 or ident[1] in self.codec.scalings)

    def datagram(self, axes: int) -> bytes:
        rng, r = self.rng, self.rng.random()
        if not self.hostile:  # never a valid one: a NaN target, or bytes that are no datagram
            return encode_native([math.nan] * axes, rng.randrange(1 << 32)) if r < 0.3 else \
                MAGIC + bytes([rng.choice([0, 2, 255])]) + rng.randbytes(rng.randrange(0, 30))
        if r < 0.25:  # native, random floats (NaN, inf, huge, tiny included)
            values = [rng.choice([math.nan, math.inf, -math.inf, 1e30, -1e-30, rng.uniform(-1, 1)])
                      for _ in range(rng.randrange(0, 8))]
            return encode_native(values, rng.randrange(1 << 32)) if len(values) <= 6 else rng.randbytes(40)
        if r < 0.45:  # a native header with random bytes after it
            return MAGIC + rng.randbytes(rng.randrange(0, 40))
        if r < 0.65:  # text, plausible and not
            parts = [rng.choice(["0.5", "-1", "1.0001", "nan", "inf", "A1=0.2", "x", "", "1e400", "-0"])
                     for _ in range(rng.randrange(0, 8))]
            return rng.choice([",", ";", " ", "\t"]).join(parts).encode() + rng.choice([b"", b"\n", b"\r\n"])
        if r < 0.8:  # a native header with another version or axis count
            return struct.pack("<4sBBHI", MAGIC, rng.randrange(256), rng.randrange(256), 0,
                               rng.randrange(1 << 32)) + rng.randbytes(4 * rng.randrange(8))
        return rng.randbytes(rng.randrange(0, 1500))


def fuzz(frames: int, datagrams: int, seed: int = 1, per_cycle: int = 20, hostile: bool = True) -> dict:
    """hostile: random frames of every kind, valid-length protocol frames included (they fault
    the machine, which is reset and re-armed); otherwise only frames and datagrams that must be
    refused, and the machine must keep running through all of them."""
    cfg = load_preset("motion-base-3dof")
    m = Machine(cfg, supervised=True)
    sup, gw = m.supervised.supervisor, m.gateway
    inp = m.supervised.input
    gen = Generator(gw.codec, seed, hostile)
    period = 1.0 / cfg.cycle_hz
    limits = {a.node: a.cfg.limits.max_torque + 1e-4 * a.cfg.drive.rated_torque for a in gw.axes.values()}
    state = {"frames": 0, "datagrams": 0, "bad_by_construction": 0, "resets": 0, "arms": 0,
             "commands": 0, "max_torque_ratio": 0.0, "next_motion": 0.0, "seq": 0}
    port0 = (gw.port.frames_in, gw.port.bad_frames + gw.port.foreign_frames)
    input0 = inp.accepted + inp.dropped_total
    motion_sent = 0

    def check(frames_out):
        for f in frames_out:
            if f.arbitration_id & 0x780 == 0x200:
                msg = gw.codec.decode(f)
                if isinstance(msg, TorqueCommand):
                    state["commands"] += 1
                    ratio = abs(msg.torque) / limits[msg.node]
                    state["max_torque_ratio"] = max(state["max_torque_ratio"], ratio)
                    if ratio > 1.0:
                        raise AssertionError(f"torque beyond its limit: {msg}")

    legit = 0  # the emulator's own frames, which reach the gateway too

    def trace(t, sender, f):
        nonlocal legit
        if sender == 0:
            check([f])
        elif sender == 1:
            legit += 1

    m.runner.trace = trace
    states: dict[str, int] = {}

    def on_tick(idx, t):
        nonlocal motion_sent
        if idx != 0:
            return
        if t >= state["next_motion"]:  # the motion software, 60 Hz
            v = 0.02 * math.sin(2 * math.pi * 0.3 * t)
            inp.on_datagram(encode_native([v, -v, 0.5 * v], state["seq"]), t)
            state["seq"] += 1
            motion_sent += 1
            state["next_motion"] = t + 1 / 60
        st = sup.state.value
        states[st] = states.get(st, 0) + 1
        if st in ("fault", "estop"):
            sup.reset(t)
            state["resets"] += 1
        elif st == "parked" and inp.fresh(t):
            sup.arm(t)
            state["arms"] += 1
        if t < 1.0:
            return
        batch = []
        for _ in range(min(per_cycle, frames - state["frames"])):
            f, bad = gen.frame()
            batch.append(f)
            state["bad_by_construction"] += bad
        state["frames"] += len(batch)
        if batch:
            m.runner.send(BUS, batch, t)
        for _ in range(min(per_cycle, datagrams - state["datagrams"])):
            inp.on_datagram(gen.datagram(len(cfg.axes)), t)
            state["datagrams"] += 1

    t_end = 1.0 + max(frames, datagrams) / per_cycle * period + 0.2
    m.run(t_end, on_tick)
    frames_in, counted_bad = gw.port.frames_in - port0[0], gw.port.bad_frames + gw.port.foreign_frames - port0[1]
    taken = inp.accepted + inp.dropped_total - input0
    doc = {"mode": "hostile" if hostile else "refused", "frames": state["frames"],
           "datagrams": state["datagrams"], "seed": seed,
           "simulated_s": round(t_end, 3),
           "gateway_frames_in": frames_in, "expected_frames_in": state["frames"] + legit,
           "bad_by_construction": state["bad_by_construction"], "counted_bad_or_foreign": counted_bad,
           "datagrams_counted": taken, "datagrams_expected": state["datagrams"] + motion_sent,
           "datagrams_accepted": inp.accepted, "datagrams_dropped": dict(inp.dropped),
           "emulator_bad_frames": m.emulator.port.bad_frames, "emulator_foreign_frames": m.emulator.port.foreign_frames,
           "commands_checked": state["commands"], "max_torque_over_limit": round(state["max_torque_ratio"], 4),
           "machine_resets": state["resets"], "arms": state["arms"], "final_state": sup.state.value,
           "cycles_by_state": states,
           "axis_faults": sum(len(a.stats.fault_reasons) for a in gw.axes.values())}
    doc["ok"] = (doc["gateway_frames_in"] == doc["expected_frames_in"]
                 and doc["counted_bad_or_foreign"] >= doc["bad_by_construction"]
                 and doc["datagrams_counted"] == doc["datagrams_expected"]
                 and doc["max_torque_over_limit"] <= 1.0)
    if not hostile:  # every one refused and counted, and the machine never left running
        doc["ok"] = doc["ok"] and (doc["counted_bad_or_foreign"] == doc["bad_by_construction"] == doc["frames"]
                                   and inp.accepted == motion_sent and doc["final_state"] == "running"
                                   and doc["axis_faults"] == 0)
    return doc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--datagrams", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mode", choices=("hostile", "refused", "both"), default="both")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    modes = ("hostile", "refused") if args.mode == "both" else (args.mode,)
    docs = [fuzz(args.frames, args.datagrams, args.seed, hostile=mode == "hostile") for mode in modes]
    if args.json:
        print(json.dumps(docs, indent=2))
    else:
        for doc in docs:
            for k, v in doc.items():
                print(f"{k:26s} {v}")
            print()
    return 0 if all(d["ok"] for d in docs) else 1


if __name__ == "__main__":
    sys.exit(main())
