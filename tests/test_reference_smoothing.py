"""The service's reference low-pass: a stream of steps makes a smooth reference within the axis'
limits, the machine still parks exactly, and the torque inverse keeps its compensation on a cue
streamed as motion software sends it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gateway.bench.motions import library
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


def _streamed(bandwidth: float, seconds: float = 6.0, rate: float = 60.0):
    """The default machine's service armed on the bench cue, streamed as native datagrams at `rate`."""
    cfg = map_axes(CFG, lambda a: dataclasses.replace(a, motion=dataclasses.replace(a.motion,
                                                                                      reference_bandwidth=bandwidth)))
    cue = library()[0]
    m = Machine(cfg, supervised=True)
    st = {"next": 0.0, "seq": 0, "armed": None}
    accel = []

    def send(idx, t):
        if idx != 0:
            return
        if t >= st["next"]:
            v = float(cue(t - st["armed"]).position) if st["armed"] is not None else 0.0
            m.supervised.input.on_datagram(encode_native([v, v, v], st["seq"]), t)
            st["seq"] += 1
            st["next"] += 1.0 / rate
        if st["armed"] is not None and t - st["armed"] > 2.0:
            accel.append(m.gateway.axes["front"].reference.acceleration)

    m.run(1.5, send)
    sup = m.supervised.supervisor
    assert sup.state == MachineState.PARKED, sup.reason
    sup.arm(m.runner.t)
    st["armed"] = m.runner.t
    m.run(m.runner.t + seconds, send)
    assert sup.state == MachineState.RUNNING, sup.reason
    return m, np.array(accel), send


@pytest.mark.parametrize("bandwidth", [60.0, 100.0])
def test_a_stream_of_steps_gives_a_smooth_reference_within_the_limits(bandwidth):
    limit = CFG.axes["front"].motion.max_acceleration
    m, accel, _ = _streamed(bandwidth)
    change = float(np.sqrt(np.mean(np.diff(accel) ** 2)))
    assert change < 0.1 * limit, change  # the ramp alone: ~0.9 x the limit, switching every cycle
    assert np.max(np.abs(accel)) <= limit + 1e-9


def test_the_torque_inverse_keeps_its_compensation_on_a_streamed_cue_and_the_machine_parks_exactly():
    m, _, send = _streamed(CFG.axes["front"].motion.reference_bandwidth, seconds=8.0)
    assert m.gateway.axes["front"].controller.reach > 0.9
    sup = m.supervised.supervisor
    assert sup.status(m.runner.t)["axes"]["front"]["compensation"] > 0.5  # what status and metrics report
    sup.park(m.runner.t)
    m.run(m.runner.t + 8.0, send)
    assert sup.state == MachineState.PARKED, sup.reason
    for name, a in m.gateway.axes.items():
        assert a.reference.position == CFG.axes[name].motion.park_position
        assert a.reference.velocity == 0.0 and a.reference.acceleration == 0.0
