"""Fault injection: the emulator's bus and drives misbehaving on a schedule. Sans-I/O.

A `FaultInjector` wraps an `EmulatorCore` and has the same interface (on_frame, on_tick), so
the lock-step runner, the real-time runner and `lashgate emulate --inject` all use it alike.
Faults are given as specs, in text (the command line) or as tables (a TOML file):

    KIND[:PARAM=VALUE,...][@START[-END]]       e.g.  loss:p=0.2@1-5   encoder_jump:axis=front,step=0.02@3

Frame faults act on the frames the drives send (dir=out, the default) or receive (dir=in),
optionally of one axis only (axis=NAME):

    loss       p            each frame lost with probability p
    burst      p, length    with probability p a frame starts a burst of `length` lost frames
    delay      mean, jitter each frame held mean + uniform(0, jitter) s (released at the next call
                            after it is due: the resolution is the core's call rate)
    duplicate  p            a frame sent twice
    reorder    p            a frame held back and sent after the next one
    corrupt    p, bits      `bits` random bits of the payload flipped (the DLC kept)
    dlc        p            the payload one byte shorter or longer

Drive faults act on one axis (axis=NAME, required except for bus_off):

    stale_alive             the feedback alive counter stops advancing (the data keep coming)
    stuck_encoder  which    the motor (default) or load encoder reading frozen
    encoder_jump   step, which   the reading jumps by `step` rad (default 0.02) and stays offset
    drive_fault    code     the drive latches a fault and sends EMCY (code: an ErrorCode name,
                            default over_current); instantaneous at START
    command_ignored         the drive takes frames (its watchdog fed) but holds its last torque
                            setpoint: only a command-path check sees it (ODrive: Get_Torques)
    bus_off                 the drive (all drives without axis=) neither sends nor receives

Without @ a fault is active from 0 for ever; END is exclusive. Random draws come from one
seeded generator, so a run is repeatable. Every frame a fault touches is counted per kind.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from dataclasses import dataclass, field
from typing import Mapping

import can

from gateway.protocol import ErrorCode

FRAME_FAULTS = {
    "loss": {"p": 0.1},
    "burst": {"p": 0.01, "length": 5},
    "delay": {"mean": 0.001, "jitter": 0.0},
    "duplicate": {"p": 0.05},
    "reorder": {"p": 0.05},
    "corrupt": {"p": 0.01, "bits": 1},
    "dlc": {"p": 0.01},
}
DRIVE_FAULTS = {
    "stale_alive": {},
    "stuck_encoder": {"which": "motor"},
    "encoder_jump": {"step": 0.02, "which": "motor"},
    "drive_fault": {"code": "over_current"},
    "command_ignored": {},
    "bus_off": {},
}
_COMMON = {"axis": None, "dir": "out"}
_WHICH = ("motor", "load")


class FaultSpecError(ValueError):
    """A fault spec that cannot be used, with the reason."""


@dataclass(frozen=True)
class Fault:
    kind: str
    start: float = 0.0
    end: float | None = None  # exclusive; None: for ever
    params: Mapping[str, object] = field(default_factory=dict, hash=False)

    def active(self, t: float) -> bool:
        return t >= self.start and (self.end is None or t < self.end)

    def __getitem__(self, name: str):
        return self.params[name]

    def describe(self) -> str:
        window = f"@{self.start:g}" + (f"-{self.end:g}" if self.end is not None else "")
        shown = {k: v for k, v in self.params.items() if v is not None and not (k == "dir" and v == "out")}
        args = ",".join(f"{k}={v}" for k, v in shown.items())
        return f"{self.kind}{':' + args if args else ''}{window}"


def _seconds(value) -> bool:
    """A time a window can hold: a number (not a bool) and finite; a fault at inf would never
    happen, and say nothing."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def make_fault(kind: str, start: float = 0.0, end: float | None = None, **given) -> Fault:
    """A checked Fault: known kind, known parameters of the right type and range."""
    defaults = FRAME_FAULTS.get(kind, DRIVE_FAULTS.get(kind))
    if defaults is None:
        raise FaultSpecError(f"unknown fault {kind!r} (known: {', '.join(sorted(FRAME_FAULTS | DRIVE_FAULTS))})")
    allowed = {**_COMMON, **defaults}
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise FaultSpecError(f"{kind}: unknown parameter {unknown[0]!r} (known: {', '.join(sorted(allowed))})")
    params = dict(allowed)
    for name, value in given.items():
        params[name] = _typed(kind, name, value, allowed[name])
    if not (_seconds(start) and start >= 0.0) or (end is not None and not (_seconds(end) and end > start)):
        raise FaultSpecError(f"{kind}: the window must be START >= 0 and END > START, finite, in s, got {start}-{end}")
    if "p" in params and not 0.0 <= params["p"] <= 1.0:
        raise FaultSpecError(f"{kind}: p must be in [0, 1], got {params['p']}")
    for name in ("length", "bits"):
        if name in params and not 1 <= params[name] <= 64:
            raise FaultSpecError(f"{kind}: {name} must be 1..64, got {params[name]}")
    for name in ("mean", "jitter"):
        if name in params and not 0.0 <= params[name] <= 10.0:
            raise FaultSpecError(f"{kind}: {name} must be 0..10 s, got {params[name]}")
    if params["dir"] not in ("out", "in"):
        raise FaultSpecError(f"{kind}: dir must be out or in, got {params['dir']!r}")
    if params.get("which", "motor") not in _WHICH:
        raise FaultSpecError(f"{kind}: which must be motor or load, got {params['which']!r}")
    if kind in DRIVE_FAULTS and kind != "bus_off" and params["axis"] is None:
        raise FaultSpecError(f"{kind}: needs axis=NAME")
    if kind == "drive_fault":
        try:
            params["code"] = ErrorCode[str(params["code"]).upper()]
        except KeyError:
            raise FaultSpecError(f"drive_fault: unknown code {params['code']!r} (known: "
                                 f"{', '.join(c.name.lower() for c in ErrorCode if c)})") from None
    return Fault(kind, float(start), None if end is None else float(end), params)


def _typed(kind: str, name: str, value, default):
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        try:
            v = type(default)(value) if not isinstance(value, str) or type(default) is float else int(value)
        except (TypeError, ValueError):
            raise FaultSpecError(f"{kind}: {name} must be a number, got {value!r}") from None
        if v != v or v in (float("inf"), float("-inf")):
            raise FaultSpecError(f"{kind}: {name} must be finite, got {value!r}")
        return v
    if not isinstance(value, str):
        raise FaultSpecError(f"{kind}: {name} must be a name, got {value!r}")
    return value


def parse_fault(text: str) -> Fault:
    """A Fault from its text form KIND[:PARAM=VALUE,...][@START[-END]]."""
    body, _, window = text.strip().partition("@")
    kind, _, args = body.partition(":")
    given = {}
    for item in filter(None, (a.strip() for a in args.split(","))):
        name, eq, value = item.partition("=")
        if not eq or not name:
            raise FaultSpecError(f"{text!r}: expected PARAM=VALUE, got {item!r}")
        given[name.strip()] = value.strip()
    start, end = 0.0, None
    if window:
        a, dash, b = window.partition("-")
        try:
            start = float(a)
            end = float(b) if dash else None
        except ValueError:
            raise FaultSpecError(f"{text!r}: expected @START or @START-END in seconds, got @{window}") from None
    return make_fault(kind.strip(), start, end, **given)


def faults_from_tables(tables: list, source: str) -> list[Fault]:
    """Faults from a TOML document's [[fault]] tables: kind, start, end and the parameters."""
    out = []
    for i, table in enumerate(tables):
        if not isinstance(table, dict) or "kind" not in table:
            raise FaultSpecError(f"{source}: fault {i + 1}: a table with at least kind = \"...\"")
        t = dict(table)
        kind = t.pop("kind")
        start, end = t.pop("start", 0.0), t.pop("end", None)
        try:
            out.append(make_fault(str(kind), start, end, **t))
        except FaultSpecError as exc:
            raise FaultSpecError(f"{source}: fault {i + 1}: {exc}") from None
        except TypeError:
            raise FaultSpecError(f"{source}: fault {i + 1}: start and end must be numbers") from None
    return out


class FaultInjector:
    """An EmulatorCore behind a fault schedule. Same interface as the core it wraps."""

    def __init__(self, core, faults: list[Fault], seed: int = 0):
        self.core = core
        self.codec = core.codec
        self.bus_time = getattr(core, "bus_time", False)  # as the drives behind it
        self.faults = list(faults)
        for f in self.faults:
            axis = f.params.get("axis")
            if axis is not None and axis not in core.by_name:
                raise FaultSpecError(f"{f.kind}: no axis {axis!r} (axes: {', '.join(core.by_name)})")
            if f.kind == "stale_alive":
                for face, profile, how in (("canopen", "cia402", "counts each TPDO by the SYNC it answers"),
                                           ("odrive", "odrive", "times each estimate by its arrival")):
                    if getattr(core, face, None) is not None:
                        raise FaultSpecError(f"stale_alive: the {profile} profile's frames carry no alive counter "
                                             f"to freeze (the gateway {how})")
            if f.kind in ("stuck_encoder", "encoder_jump"):
                self._encoder(core.by_name[axis], f["which"])  # refused now, not when the fault is due
        self._frame_faults = any(f.kind in FRAME_FAULTS or f.kind == "bus_off" for f in self.faults)
        self._nodes = [core.by_name[f["axis"]].node if f["axis"] is not None else None for f in self.faults]
        self._rng = random.Random(seed)
        # state per fault, by its index in the schedule (two equal specs are two faults)
        self._on: set[int] = set()  # drive faults currently applied
        self._burst_left: dict[int, int] = {}
        self._held: dict[int, can.Message] = {}  # reorder: the frame held back
        self._delayed: list[tuple[float, int, str, can.Message]] = []  # (due, seq, dir, frame)
        self._seq = 0
        self.counts: Counter = Counter()  # frames (or events) each kind of fault touched
        self.by_message: Counter = Counter()  # (fault kind, message kind) -> frames touched

    # ------------------------------------------------------------------ core interface
    def on_frame(self, frame: can.Message, t: float) -> list[can.Message]:
        ready, out = self._prepare(t)
        for f in self._filter(frame, t, "in"):
            out.extend(self.core.on_frame(f, t))
        return ready + self._emit(out, t)

    def on_tick(self, t: float) -> list[can.Message]:
        ready, out = self._prepare(t)
        out.extend(self.core.on_tick(t))
        return ready + self._emit(out, t)

    # ------------------------------------------------------------------ internals
    def _prepare(self, t: float) -> tuple[list[can.Message], list[can.Message]]:
        """Apply the drive faults due now and deliver the delayed frames that are due. Returns the
        frames ready to go (delayed ones, through the outgoing faults already) and the new ones."""
        ready: list[can.Message] = []
        fresh: list[can.Message] = []
        for i, f in enumerate(self.faults):
            if f.kind in DRIVE_FAULTS and f.kind != "bus_off":
                on = f.active(t)
                if on and i not in self._on:
                    self._on.add(i)
                    fresh.extend(self._apply(f, t))
                elif not on and i in self._on and f.end is not None:
                    self._on.discard(i)
                    self._remove(f)
            elif i in self._held and not f.active(t):  # a reorder window closed: let its frame go
                ready.append(self._held.pop(i))
        if self._delayed and self._delayed[0][0] <= t:
            due = [d for d in self._delayed if d[0] <= t]
            self._delayed = [d for d in self._delayed if d[0] > t]
            for _, _, direction, frame in due:
                if direction == "in":
                    fresh.extend(self.core.on_frame(frame, t))
                else:
                    ready.append(frame)
        return ready, fresh

    def _emit(self, frames: list[can.Message], t: float) -> list[can.Message]:
        return [g for frame in frames for g in self._filter(frame, t, "out")]

    def _apply(self, f: Fault, t: float) -> list[can.Message]:
        drive = self.core.by_name[f["axis"]]
        self.counts[f.kind] += 1
        if f.kind == "stale_alive":
            drive.alive_frozen = True
        elif f.kind == "stuck_encoder":
            self.core.advance_to(t)  # stuck at the angle of this moment
            enc = self._encoder(drive, f["which"])
            angle = drive.plant.theta_m if f["which"] == "motor" else drive.plant.theta_l
            enc.stuck_at = enc.quantise(angle)
        elif f.kind == "encoder_jump":
            self._encoder(drive, f["which"]).offset += f["step"]
        elif f.kind == "drive_fault":
            return self.core.inject_fault(f["axis"], f["code"], t)
        elif f.kind == "command_ignored":
            drive.commands_ignored = True
        return []

    def _remove(self, f: Fault) -> None:
        drive = self.core.by_name[f["axis"]]
        if f.kind == "stale_alive":
            drive.alive_frozen = False
        elif f.kind == "stuck_encoder":
            self._encoder(drive, f["which"]).stuck_at = None
        elif f.kind == "encoder_jump":
            self._encoder(drive, f["which"]).offset -= f["step"]
        elif f.kind == "command_ignored":
            drive.commands_ignored = False

    @staticmethod
    def _encoder(drive, which: str):
        enc = drive.motor_encoder if which == "motor" else drive.load_encoder
        if enc is None:
            raise FaultSpecError(f"axis {drive.name} has no {which} encoder")
        return enc

    def _filter(self, frame: can.Message, t: float, direction: str) -> list[can.Message]:
        """The frames that get through the active frame faults (and bus-off) in this direction."""
        if not self._frame_faults:
            return [frame]
        ident = self.codec.identify(frame.arbitration_id)
        node = ident[1] if ident else None
        frames = [frame]
        message = ident[0] if ident else "foreign"
        for i, f in enumerate(self.faults):
            if not f.active(t):
                continue
            target = self._nodes[i]
            if target is not None and node != target:
                continue
            if f.kind == "bus_off":
                if node or target is None:  # the drives' own frames; SYNC (node 0) only when all are off
                    self.counts["bus_off"] += len(frames)
                    self.by_message[("bus_off", message)] += len(frames)
                    return []
                continue
            if f.kind not in FRAME_FAULTS or f["dir"] != direction:
                continue
            before = self.counts[f.kind]
            frames = [g for fr in frames for g in self._one(i, f, fr, t, direction)]
            self.by_message[(f.kind, message)] += self.counts[f.kind] - before
            if not frames:
                break
        return frames

    def _one(self, i: int, f: Fault, frame: can.Message, t: float, direction: str) -> list[can.Message]:
        rng, kind = self._rng, f.kind
        if kind == "loss":
            if rng.random() < f["p"]:
                self.counts[kind] += 1
                return []
        elif kind == "burst":
            left = self._burst_left.get(i, 0)
            if left == 0 and rng.random() < f["p"]:
                left = f["length"]
            if left:
                self._burst_left[i] = left - 1
                self.counts[kind] += 1
                return []
        elif kind == "delay":
            due = t + f["mean"] + (rng.uniform(0.0, f["jitter"]) if f["jitter"] else 0.0)
            self.counts[kind] += 1
            self._delayed.append((due, self._seq, direction, frame))
            self._delayed.sort(key=lambda d: d[:2])
            self._seq += 1
            return []
        elif kind == "duplicate":
            if rng.random() < f["p"]:
                self.counts[kind] += 1
                return [frame, _copy(frame)]
        elif kind == "reorder":
            held = self._held.pop(i, None)
            if held is not None:
                return [frame, held]
            if rng.random() < f["p"]:
                self.counts[kind] += 1
                self._held[i] = frame
                return []
        elif kind == "corrupt":
            if rng.random() < f["p"] and len(frame.data):
                self.counts[kind] += 1
                data = bytearray(frame.data)
                for _ in range(f["bits"]):
                    bit = rng.randrange(len(data) * 8)
                    data[bit // 8] ^= 1 << (bit % 8)
                return [_copy(frame, bytes(data))]
        elif kind == "dlc":
            if rng.random() < f["p"]:
                self.counts[kind] += 1
                data = bytes(frame.data)
                data = data[:-1] if data and (len(data) == 8 or rng.random() < 0.5) else data + b"\x00"
                return [_copy(frame, data)]
        return [frame]


def _copy(frame: can.Message, data: bytes | None = None) -> can.Message:
    d = bytes(frame.data) if data is None else data
    return can.Message(arbitration_id=frame.arbitration_id, data=d, dlc=len(d), is_extended_id=frame.is_extended_id,
                       timestamp=frame.timestamp)
