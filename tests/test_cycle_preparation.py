"""The work of a cycle that needs no feedback is done once its SYNC is out (GatewayCore.after_tick);
the commands are exactly those of a gateway that does it all when the feedback comes, and a
controller that fails while preparing faults its axis as a failing step does."""

from __future__ import annotations

import math

import numpy as np

from gateway.bench.simulate import simulate
from gateway.config import load_preset
from gateway.control import AxisFeedback, Reference, make_controller
from gateway.control.torque_inverse import TorqueInverse
from gateway.core import GatewayCore

CFG = load_preset("motion-base-3dof")


def _torques(prepared: bool) -> list[float]:
    """The default torque inverse over 3 s of a two-tone motion, fed the same made-up feedback
    (the load lagging the reference, a play's width of twist that reverses): prepare() before each
    step, or not."""
    axis = CFG.axes["front"]
    dt = 1.0 / CFG.cycle_hz
    ctrl = make_controller(axis, dt)
    assert isinstance(ctrl, TorqueInverse)
    out, torque = [], 0.0
    for i in range(int(3.0 / dt)):
        t = i * dt
        w1, w2 = 2 * math.pi * 0.35, 2 * math.pi * 1.3
        ref = Reference(0.12 * math.sin(w1 * t) + 0.03 * math.sin(w2 * t),
                        0.12 * w1 * math.cos(w1 * t) + 0.03 * w2 * math.cos(w2 * t),
                        -0.12 * w1 ** 2 * math.sin(w1 * t) - 0.03 * w2 ** 2 * math.sin(w2 * t))
        load = ref.position - 1e-3 * math.sin(w1 * (t - 0.01))
        motor = load + 2.2e-3 * math.copysign(1.0, math.cos(w2 * t)) + torque / 4e4
        fb = AxisFeedback(motor, ref.velocity * 0.98, load, torque)
        if prepared:
            ctrl.prepare(ref, dt)
        torque = max(-1200.0, min(1200.0, ctrl.step(ref, fb, dt)))
        out.append(torque)
    return out


def test_preparing_a_torque_inverse_changes_none_of_its_torques():
    plain, prepared = _torques(False), _torques(True)
    assert np.ptp(plain) > 100.0  # the case moves: the comparison is not of zeros
    assert prepared == plain


def test_a_gateway_that_prepares_after_each_tick_sends_the_same_commands(monkeypatch):
    """The default machine in lock-step: every enabled cycle's command follows a prepared plan,
    and every channel of each axis' trace is bit for bit that of a gateway whose after_tick does nothing."""
    used = {"planned": 0, "commands": 0}
    shape = TorqueInverse.shape

    def counting(self, reference, feedback, dt):
        planned = self._planned
        used["planned"] += planned is not None and planned[0] == reference and planned[1] == dt
        used["commands"] += 1
        return shape(self, reference, feedback, dt)

    monkeypatch.setattr(TorqueInverse, "shape", counting)
    prepared = simulate(CFG, 1.5)
    assert used["commands"] > 1000 and used["planned"] == used["commands"]
    monkeypatch.setattr(GatewayCore, "after_tick", lambda self: None)
    plain = simulate(CFG, 1.5)
    for name in CFG.axes:
        for channel, values in prepared[name].data.items():  # the commands, and all that follows from them
            assert np.array_equal(values, plain[name][channel], equal_nan=True), (name, channel)


def test_a_controller_that_fails_while_preparing_faults_its_axis_to_zero_torque(monkeypatch):
    """An arithmetic failure in the preparation is the controller's, as in its step: that axis
    faults (zero torque, Enable=0) and the others run on, as they would with a failing step."""
    from gateway.axis import AxisState
    from tests.harness import Machine

    plan = TorqueInverse._plan

    def failing(self, reference, dt):
        if self is m.gateway.axes["front"].controller and m.runner.t >= 1.0:
            raise ArithmeticError("play estimate is not finite")
        return plan(self, reference, dt)

    m = Machine(CFG)
    monkeypatch.setattr(TorqueInverse, "_plan", failing)
    m.gateway.enable(0.0)
    m.run(0.99)
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())
    m.run(1.2)
    front = m.gateway.axes["front"]
    assert front.state == AxisState.FAULT and front.fault_reason == "controller failed: play estimate is not finite"
    assert all(a.state == AxisState.ENABLED for n, a in m.gateway.axes.items() if n != "front")
    last = [msg for t, msg in m.decoded(since=1.1, sender=0) if getattr(msg, "node", None) == front.node
            and type(msg).__name__ == "TorqueCommand"]
    assert last and all(c.torque == 0.0 and not c.enable for c in last)
