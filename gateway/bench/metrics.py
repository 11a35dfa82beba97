"""Bench figures (docs/algorithms.md §6), all SI, computed from a run's trace and its twin's.

The controlled variable is the load angle for position loops and the motor speed for speed
loops (TU/e report), compared with the reference. Oscillation is measured on the error y − r over
the final window, so a tracked cue does not count as oscillation; with the TU/e report's constant
speed reference that is the oscillation of the speed itself.
"""

from __future__ import annotations

import math

import numpy as np

from gateway.bench.simulate import AxisTrace


def controlled(tr: AxisTrace) -> tuple[np.ndarray, np.ndarray]:
    if tr.speed_loop:
        return tr["omega_m"], tr["ref_velocity"]
    return tr["theta_l"], tr["ref_position"]


def oscillation(x: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    """Peak-to-peak and frequency (from mean crossings) of a signal over its span."""
    if len(x) < 3:
        return 0.0, 0.0
    p2p = float(np.max(x) - np.min(x))
    centred = x - np.mean(x)
    signs = np.signbit(centred)
    crossings = int(np.count_nonzero(signs[1:] != signs[:-1]))
    span = float(t[-1] - t[0])
    hz = crossings / 2.0 / span if span > 0 and crossings >= 2 else 0.0
    return p2p, hz


def score(tr: AxisTrace, twin: AxisTrace | None, *, start: float = 0.0, osc_window: float = 1.0) -> dict:
    t = tr["t"]
    sel = t >= start
    y, r = controlled(tr)
    e = (y - r)[sel]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    rms = float(np.sqrt(np.mean(e ** 2))) if len(e) else 0.0
    final = t >= t[-1] - osc_window
    osc_p2p, osc_hz = oscillation((y - r)[final], t[final])
    contacts = [v for (tc, v) in tr.contacts if tc >= start]
    m = {
        "rms_error": rms,
        "peak_error": float(np.max(np.abs(e))) if len(e) else 0.0,
        "osc_p2p": osc_p2p,
        "osc_hz": osc_hz,
        "time_in_gap": float(np.sum(tr["in_contact"][sel] < 0.5) * dt),
        "contacts": len(contacts),
        "closing_speed_max": max(contacts, default=0.0),
        "torque_rms": float(np.sqrt(np.mean(tr["motor_torque"][sel] ** 2))),
        "torque_peak": float(np.max(np.abs(tr["motor_torque"][sel]))),
        "load_accel_peak": float(np.max(np.abs(tr["load_accel"][sel]))),
    }
    if twin is not None:
        ty, tref = controlled(twin)
        te = (ty - tref)[sel]
        twin_rms = float(np.sqrt(np.mean(te ** 2))) if len(te) else 0.0
        m["twin_rms_error"] = twin_rms
        m["rms_error_ratio"] = rms / twin_rms if twin_rms > 0 else math.inf
        m["shock_peak"] = float(np.max(np.abs(tr["load_accel"][sel] - twin["load_accel"][sel])))
        m.update(seat_shock(tr, twin, start))
    return m


PERCEPTION = 0.035  # m/s²: the smallest seat acceleration a seated person perceives


def seat_shock(tr: AxisTrace, twin: AxisTrace, start: float) -> dict:
    """The shock at the seat: the load's acceleration beyond the twin's, as the mean over each
    trace interval (the change of load speed over it, so an impact between two samples is never
    missed), times the seat radius, in m/s²; its jerk (m/s³); and the time it is perceptible."""
    t = tr["t"]
    n = min(len(t), len(twin["t"]))
    if n < 3:
        return {}
    dt = np.diff(t[:n])
    extra = tr.seat_radius * (np.diff(tr["omega_l"][:n]) - np.diff(twin["omega_l"][:n])) / dt
    sel = t[1:n] >= start
    if not sel.any():
        return {}
    jerk = np.diff(extra) / dt[1:]
    return {"seat_shock_peak": float(np.max(np.abs(extra[sel]))),
            "seat_shock_rms": float(np.sqrt(np.mean(extra[sel] ** 2))),
            "seat_jerk_peak": float(np.max(np.abs(jerk[sel[1:]]))) if sel[1:].any() else 0.0,
            "seat_perceptible_s": float(np.sum(dt[sel][np.abs(extra[sel]) > PERCEPTION]))}
