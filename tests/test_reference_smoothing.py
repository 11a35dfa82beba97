"""The service's reference from a motion stream: the low-pass, and the B-spline rebuilt between
samples, make a smooth reference within the axis' limits; streamed as motion software sends it,
a cue drives the torque inverse as the cue itself would; the machine still parks exactly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gateway.bench.motions import MotionFromArming, library
from gateway.bench.variants import map_axes
from gateway.config import load_preset
from gateway.machine import MachineState
from gateway.motion.setpoints import encode_native
from gateway.motion.smoothing import ReferenceSmoother
from tests.harness import Machine

CFG = load_preset("motion-base-3dof")
DT = 1.0 / CFG.cycle_hz


def test_the_low_pass_stays_within_the_speed_and_acceleration_it_is_given_and_lands_exactly():
    """Its input: a ramp that chatters between ±3 rad/s² every step around a moving target, then
    stops; the output's acceleration never exceeds 3, its speed never the input's largest, and it
    ends on the input exactly."""
    s = ReferenceSmoother(100.0)
    x, v, top_v, top_a = 0.0, 0.0, 0.0, 0.0
    for i in range(3000):
        a = (3.0 if i % 2 else -3.0) if i < 1500 else (-3.0 if v > 0 else 0.0)
        a = 3.0 if i < 50 else a
        v_new = max(0.0, v + a * DT)
        x += v_new * DT
        a, v = (v_new - v) / DT, v_new
        top_v = max(top_v, v)
        s.step(x, v, a, DT)
        top_a = max(top_a, abs(s.acceleration))
        assert s.velocity <= top_v + 1e-9
    assert top_a <= 3.0 + 1e-9
    assert (s.position, s.velocity, s.acceleration) == (x, 0.0, 0.0) and s.at_rest


def _streamed(interpolation: str = "b-spline", bandwidth: float = 0.0, seconds: float = 6.0, rate: float = 60.0,
              exact: bool = False):
    """The default machine's service armed on the bench cue, streamed as native datagrams at `rate`
    (exact: the same run with the cue itself as the reference). Returns the machine, and the front
    axis' reference acceleration and torque command every cycle after 2 s armed."""
    cfg = dataclasses.replace(CFG, input=dataclasses.replace(CFG.input, interpolation=interpolation))
    cfg = map_axes(cfg, lambda a: dataclasses.replace(a, motion=dataclasses.replace(a.motion,
                                                                                     reference_bandwidth=bandwidth)))
    cue = library()[0]
    m = Machine(cfg, supervised=True)
    source = MotionFromArming(m.supervised.supervisor, cue) if exact else None
    if source is not None:
        m.gateway.references = source
    st = {"next": 0.0, "seq": 0, "armed": None}
    rows = []

    def send(idx, t):
        if idx != 0:
            return
        if t >= st["next"]:
            v = float(cue(st["next"] - st["armed"]).position) if st["armed"] is not None else 0.0
            m.supervised.input.on_datagram(encode_native([v, v, v], st["seq"]), t)
            st["seq"] += 1
            st["next"] += 1.0 / rate
        if st["armed"] is not None and t - st["armed"] > 2.0:
            front = m.gateway.axes["front"]
            rows.append((front.reference.acceleration, front.torque))

    m.run(1.5, send)
    sup = m.supervised.supervisor
    assert sup.state == MachineState.PARKED, sup.reason
    sup.arm(m.runner.t)
    st["armed"] = st["next"] = m.runner.t
    if source is not None:
        source.armed_at = m.runner.t
    m.run(m.runner.t + seconds, send)
    assert sup.state == MachineState.RUNNING, sup.reason
    x = np.array(rows)
    return m, x[:, 0], x[:, 1], send


@pytest.mark.parametrize("interpolation,bandwidth", [("hold", 60.0), ("hold", 100.0), ("b-spline", 0.0)])
def test_a_stream_of_samples_gives_a_smooth_reference_within_the_limits(interpolation, bandwidth):
    limit = CFG.axes["front"].motion.max_acceleration
    _, accel, _, _ = _streamed(interpolation, bandwidth)
    change = float(np.sqrt(np.mean(np.diff(accel) ** 2)))
    assert change < 0.1 * limit, change  # the ramp alone on held samples: ~0.9 x the limit, switching every cycle
    assert np.max(np.abs(accel)) <= limit + 1e-9


def _chatter(torque):
    return float(np.sqrt(np.mean(np.diff(torque) ** 2)))


def test_a_streamed_cue_drives_the_torque_inverse_as_the_cue_itself_would_and_the_machine_parks_exactly():
    """The default path (B-spline, no low-pass) against the cue itself: the torque command changes
    from cycle to cycle about as little (held samples: ten times more), the rms torque and the
    share of compensation are the same."""
    exact, _, torque_exact, _ = _streamed(exact=True, seconds=8.0)
    m, _, torque, send = _streamed(seconds=8.0)
    assert _chatter(torque) < 1.6 * _chatter(torque_exact), (_chatter(torque), _chatter(torque_exact))
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))  # noqa: E731
    assert rms(torque) == pytest.approx(rms(torque_exact), rel=0.05)
    c, c_exact = (g.gateway.axes["front"].controller.compensation for g in (m, exact))
    assert abs(c - c_exact) < 0.1, (c, c_exact)
    sup = m.supervised.supervisor
    assert sup.status(m.runner.t)["axes"]["front"]["compensation"] == pytest.approx(c)  # what status reports
    sup.park(m.runner.t)
    m.run(m.runner.t + 8.0, send)
    assert sup.state == MachineState.PARKED, sup.reason
    for name, a in m.gateway.axes.items():
        assert a.reference.position == CFG.axes[name].motion.park_position
        assert a.reference.velocity == 0.0 and a.reference.acceleration == 0.0
