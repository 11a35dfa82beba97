"""Bad input gets a clear error, never a crash: random config edits and random frames."""

from __future__ import annotations

import copy
import tomllib
from functools import lru_cache
from pathlib import Path

import can
from hypothesis import given, settings
from hypothesis import strategies as st

from gateway.axis import AxisState
from gateway.config import ConfigError, MachineConfig, parse_config
from gateway.protocol import TorqueCommand
from harness import Machine

ROOT = Path(__file__).resolve().parents[1]
PRESET = tomllib.loads((ROOT / "config" / "motion-base-3dof.toml").read_text())


def leaves(doc, prefix=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from leaves(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from leaves(v, prefix + (i,))
    else:
        yield prefix


LEAVES = list(leaves(PRESET))
ANY_VALUE = st.one_of(
    st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.booleans(), st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


@settings(max_examples=400, deadline=None)
@given(path=st.sampled_from(LEAVES), value=ANY_VALUE)
def test_any_edit_of_a_config_is_loaded_or_refused_with_a_config_error(path, value):
    doc = copy.deepcopy(PRESET)
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    try:
        cfg = parse_config(doc, "edited.toml")
    except ConfigError as exc:
        assert str(exc).startswith("edited.toml")
    else:
        assert isinstance(cfg, MachineConfig)


@lru_cache(maxsize=1)
def running_machine():
    from gateway.config import load_preset
    m = Machine(load_preset("motion-base-3dof"))
    m.gateway.enable(0.0)
    m.run(0.5)
    return m


FRAMES = st.builds(
    lambda can_id, data, ext: can.Message(arbitration_id=can_id, data=data, is_extended_id=ext),
    st.one_of(st.sampled_from([0x080, 0x181, 0x182, 0x183, 0x281, 0x201, 0x081, 0x701, 0x77F]),
              st.integers(0, 0x7FF)),
    st.binary(max_size=8), st.booleans(),
)


@settings(max_examples=400, deadline=None)
@given(frame=FRAMES, first=st.booleans())
def test_a_random_frame_in_a_cycle_never_crashes_the_gateway_nor_commands_beyond_limits(frame, first):
    """Every example is one whole cycle of a running machine (a copy, so no example sees another's
    state): SYNC, the random frame before or after the drives' genuine answers, the next tick.
    Each node gets at most one COMMAND, a node with fresh feedback gets one, every one is within
    the torque limit, and a faulted axis' is zero torque with Enable=0."""
    base = running_machine()
    gw, em = copy.deepcopy((base.gateway, base.emulator))
    t = base.runner.t
    period = 1.0 / gw.cfg.cycle_hz
    commands = []

    def check(out):
        """The commands one call returned, against the axes' states after that call."""
        for c in (m for m in map(gw.codec.decode, out) if isinstance(m, TorqueCommand)):
            a = gw.by_node[c.node]
            assert abs(c.torque) <= a.cfg.limits.max_torque + 1e-6
            if a.state == AxisState.FAULT:
                assert (c.torque, c.enable) == (0.0, False), a.fault_reason
            commands.append(c.node)

    answers = [a for f in gw.on_tick(t) for a in em.on_frame(f, t + period / 2)]
    for f in ([frame] + answers if first else answers + [frame]):
        check(gw.on_frame(f, t + period / 2))
    fresh = {a.node for a in gw.axes.values() if a.fresh}
    check(gw.on_tick(t + period))
    assert len(commands) == len(set(commands)), commands
    assert fresh <= set(commands)


@settings(max_examples=3000, deadline=None)
@given(frame=FRAMES)
def test_random_frames_never_crash_the_emulator(frame):
    m = running_machine()
    m.emulator.on_frame(frame, m.runner.t)


def test_after_random_frames_every_axis_is_either_still_controlled_or_faulted_at_enable_0():
    """Its own machine and its own seeded frames (no state shared with the property tests above):
    an axis the frames did not fault is still enabled and tracking; a faulted one commands zero
    torque with Enable=0."""
    import random

    from gateway.config import load_preset

    m = Machine(load_preset("motion-base-3dof"))
    m.gateway.enable(0.0)
    m.run(0.5)
    rng = random.Random(5)
    ids = [0x080, 0x181, 0x182, 0x183, 0x281, 0x081, 0x701, 0x77F]
    for k in range(300):
        frame = can.Message(arbitration_id=rng.choice(ids), data=rng.randbytes(rng.choice([1, 2, 5, 8])),
                            is_extended_id=False)
        m.gateway.on_frame(frame, m.runner.t)
    m.run(m.runner.t + 0.2)
    states = {a.state for a in m.gateway.axes.values()}
    assert AxisState.FAULT in states, "random FEEDBACK bits fault at least one axis (else this test checks nothing)"
    last = {}
    for t, msg in m.decoded(since=m.runner.t - 0.05, sender=0):
        if isinstance(msg, TorqueCommand):
            last[msg.node] = msg
    for a in m.gateway.axes.values():
        if a.state == AxisState.FAULT:
            assert not last[a.node].enable and last[a.node].torque == 0.0, a.name
        else:
            assert a.state == AxisState.ENABLED and last[a.node].enable, a.name
            assert abs(a.error) < a.cfg.watchdog.max_position_error


@lru_cache(maxsize=1)
def setpoint_input():
    from gateway.config import load_preset
    from gateway.motion.setpoint_input import SetpointInput
    return SetpointInput(load_preset("motion-base-3dof"))


@settings(max_examples=3000, deadline=None)
@given(data=st.one_of(
    st.binary(max_size=64),
    st.builds(lambda body: b"LGSP" + body, st.binary(max_size=40)),
    st.builds(lambda vals, seq: __import__("gateway.motion.setpoints", fromlist=["x"]).encode_native(vals, seq),
              st.lists(st.floats(width=32), max_size=6), st.integers(0, 2**32 - 1)),
    st.text(max_size=40).map(lambda s: s.encode("utf-8", "surrogatepass")),
))
def test_any_datagram_is_taken_within_the_soft_limits_or_counted_as_dropped(data):
    inp = setpoint_input()
    before = inp.accepted + inp.dropped_total
    taken = inp.on_datagram(data, 1.0)
    assert inp.accepted + inp.dropped_total == before + 1
    if taken:
        for name, value in inp.targets.items():
            m = inp.motion[name]
            assert m.soft_min <= value <= m.soft_max
