"""Run several controllers on one machine, each on the backlash plant and on its zero-play twin,
and collect the bench document's runs (and the traces its plots draw)."""

from __future__ import annotations

import math

import numpy as np

from gateway.bench.metrics import controlled, score
from gateway.bench.simulate import AxisTrace, simulate, zero_play
from gateway.bench.variants import with_controller
from gateway.config import ControllerConfig, MachineConfig
from gateway.control.play_estimate import resolve_sensor


def estimate_metrics(tr: AxisTrace, true_play: float, tolerance: float) -> dict:
    """backlash_estimate (the final d̂+ − d̂−, rad), estimate_error (relative to the true play),
    estimate_settle_s (from the start until it stays within tolerance; null if it never does) and
    the reference reversals before that."""
    est = tr["play_plus"] - tr["play_minus"]
    if not np.isfinite(est).all():
        return {}
    t = tr["t"]
    rel = np.abs(est - true_play) / true_play
    outside = np.nonzero(rel > tolerance)[0]
    settled_i = 0 if len(outside) == 0 else outside[-1] + 1
    settle = float(t[settled_i] - t[0]) if settled_i < len(t) else None
    v = tr["ref_velocity"]
    flips = np.nonzero(np.signbit(v[1:]) != np.signbit(v[:-1]))[0]
    reversals = None if settle is None else int(np.count_nonzero(flips < settled_i))
    return {"backlash_estimate": float(est[-1]), "true_play": true_play,
            "estimate_error": float((est[-1] - true_play) / true_play),
            "estimate_settle_s": settle, "estimate_tolerance": tolerance,
            "reversals_to_settle": reversals,
            "estimate_drift": float(np.ptp(est[t >= t[-1] - 0.5 * (t[-1] - t[0])]))}


def sensor_of(controller: ControllerConfig, has_load_encoder: bool) -> str | None:
    adaptation = getattr(controller, "adaptation", None)
    if adaptation is None:
        return None
    return resolve_sensor(adaptation.sensor, has_load_encoder)


def compare(cfg: MachineConfig, axis: str, controllers: dict[str, ControllerConfig], duration: float, *,
            start: float = 0.0, progress=lambda text: None, extra: dict | None = None,
            loaded: tuple[float, float] | None = None) -> tuple[list[dict], dict]:
    """Runs of every controller on cfg (already reduced to the axis of interest)."""
    runs, traces = [], {}
    total = 2 * len(controllers)
    for i, (label, controller) in enumerate(controllers.items()):
        machine = with_controller(cfg, controller)
        progress(f"[{2 * i + 1}/{total}] {label}: twin")
        twin = simulate(zero_play(machine), duration)[axis]
        progress(f"[{2 * i + 2}/{total}] {label}: backlash")
        tr = simulate(machine, duration)[axis]
        traces[label] = (tr, twin)
        fields = {"controller": label, **(extra or {})}
        sensor = sensor_of(controller, machine.axes[axis].encoder.has_load_encoder)
        if sensor:
            fields["sensor"] = sensor
        for plant, trace in (("backlash", tr), ("twin", twin)):
            m = score(trace, twin, start=start)
            if loaded is not None:
                m["loaded_rms_error"] = loaded_error(trace, *loaded)
            if plant == "backlash" and sensor:
                m.update(estimate_metrics(trace, machine.axes[axis].plant.shaft.backlash, 0.05))
            runs.append({**fields, "plant": plant, "metrics": m})
    return runs, traces


def loaded_error(tr: AxisTrace, t0: float, t1: float) -> float:
    y, r = controlled(tr)
    sel = (tr["t"] >= t0) & (tr["t"] < t1)
    return float(np.sqrt(np.mean((y - r)[sel] ** 2))) if sel.any() else math.nan


def metric(runs: list[dict], controller: str, key: str, plant: str = "backlash"):
    for r in runs:
        if r["controller"] == controller and r["plant"] == plant:
            return r["metrics"].get(key)
    raise KeyError((controller, plant, key))
