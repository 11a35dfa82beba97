"""Amara & Bordeneuve-Guibé's adaptive fuzzy backlash inverse (docs/algorithms.md §2): zd = yd + d̂ᵀ·X(ẏd).

The basis is on the sign of the desired load velocity: X+ when ẏd > 0, X− when ẏd < 0, and X0
at rest, whose consequent d̂0 holds the side of the last motion. The paper's indicator basis
makes zd jump by d̂+ − d̂− at every reversal; the smooth basis blends the two sides by a raised
cosine across |ẏd| < transition_speed. The estimate adapts on-line (gateway.control.play_estimate);
only the scheduled side learns, and only while the shaft-torque estimate says the gear is in
contact on that side.
"""

from __future__ import annotations

import math

from gateway.config.schema import FuzzyInverseConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.compensated import CompensatedPosition
from gateway.control.play_estimate import PlayEstimate
from gateway.control.torque_observer import observer_for


class FuzzyInverse(CompensatedPosition):
    def __init__(self, cfg: FuzzyInverseConfig, dt: float, has_load_encoder: bool):
        super().__init__(cfg.loop)
        self.cfg = cfg
        self.estimate = PlayEstimate(cfg.play, cfg.adaptation, cfg.model, has_load_encoder, dt)
        self.observer = observer_for(cfg.model, cfg.adaptation.filter_time, dt)
        self.weight = 1.0  # share of d̂+ in the offset (X+ of the basis)
        self.side = 1

    def reset_shaper(self) -> None:
        self.observer.reset()

    def basis(self, velocity: float) -> tuple[float, float]:
        """(w, dw/dẏd): the offset is w·d̂+ + (1 − w)·d̂−."""
        if velocity == 0.0:
            return self.weight, 0.0  # X0: hold the last side
        if self.cfg.basis == "indicator":
            return (1.0 if velocity > 0.0 else 0.0), 0.0
        vb = self.cfg.transition_speed
        if abs(velocity) >= vb:
            return (1.0 if velocity > 0.0 else 0.0), 0.0
        x = math.pi / 2.0 * velocity / vb
        return 0.5 + 0.5 * math.sin(x), 0.25 * math.pi / vb * math.cos(x)

    def shape(self, reference: Reference, feedback: AxisFeedback, dt: float) -> tuple[Reference, float]:
        est = self.estimate
        shaft = self.observer.step(feedback.last_torque, feedback.motor_velocity)
        if reference.velocity:
            self.side = 1 if reference.velocity > 0.0 else -1
        tracking = reference.position - (feedback.load_position if feedback.load_position is not None
                                         else feedback.motor_position)
        est.update(self.side, feedback, shaft, tracking, dt)
        w, dw = self.basis(reference.velocity)
        self.weight = w
        offset = est.minus + w * est.play
        offset_rate = est.play * dw * reference.acceleration
        return Reference(reference.position + offset, reference.velocity + offset_rate, reference.acceleration), 0.0
