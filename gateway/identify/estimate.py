"""The identification's estimates from the recorded samples. Sans-I/O: arrays in, figures out.

Per cycle the routine records the motor position and speed, the load position (where there is
a load encoder), the commanded torque and the phase. The drive's torque is the command through
its delay and lag; the shaft torque is that less the motor's inertia and friction torques
(the configured motor model): Ts = T − Jm·ω̇m − cm·ωm − Fm·sgn ωm.

- From the load encoder: motor − load = gap position + twist = a + Ts/ks + s·p/2 on a flank, with
  s = sgn Ts. A least-squares fit over the in-contact samples (|Ts| beyond a threshold) gives
  the play p and the stiffness ks.
- From the motor side only: at each slow reversal Ts goes from one flank to the other while the
  load stands nearly still; the motor's travel over that crossing, less the change of twist
  (ΔTs/ks, with ks from the load fit where there is one, else the configured one), is the play.
  The median over the reversals is taken.
- Inertia: over the sine, in contact, T = J·θ̈ + c·θ̇ + F·sgn θ̇ + k·θ + b (θ the motor angle,
  the load's in contact; k and b take the spring and weight): J is the total inertia.
"""

from __future__ import annotations

import math

import numpy as np


class IdentificationError(RuntimeError):
    """The recording does not support an estimate (too few crossings, no contact, ...)."""


def applied_torque(t, command, delay: float, lag: float) -> np.ndarray:
    """The command through the drive's dead time and first-order lag."""
    tau = delay + lag
    out = np.empty_like(command)
    y = command[0]
    for i in range(len(command)):
        dt = t[i] - t[i - 1] if i else 0.0
        if tau > 0.0 and dt > 0.0:
            y += (command[i] - y) * (1.0 - math.exp(-dt / tau))
        elif tau <= 0.0:
            y = command[i]
        out[i] = y
    return out


FRICTION_SPEED = 0.005  # rad/s: below about this the Coulomb friction's sign is taken as unknown
SMOOTH = 0.05  # s: the window that averages the encoder's quantisation out of speeds and accelerations


def smooth(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Moving average over SMOOTH seconds (centred; the ends use what there is)."""
    n = max(1, int(round(SMOOTH / np.median(np.diff(t))))) if len(t) > 1 else 1
    kernel = np.ones(n)
    return np.convolve(x, kernel, mode="same") / np.convolve(np.ones_like(x), kernel, mode="same")


def motion(rec: dict) -> tuple[np.ndarray, np.ndarray]:
    """(speed, acceleration) of the motor from its smoothed position."""
    t = rec["t"]
    w = np.gradient(smooth(rec["motor"], t), t)
    return w, np.gradient(smooth(w, t), t)


def shaft_torque(rec: dict, plant, drive) -> tuple[np.ndarray, np.ndarray]:
    """(applied motor torque, shaft torque estimate) per sample, both smoothed alike."""
    t = rec["t"]
    torque = smooth(applied_torque(t, rec["torque"], drive.delay, drive.lag), t)
    w, acc = motion(rec)
    # Coulomb friction through a smooth sign: at a reversal the speed's sign is noise
    ts = torque - plant.motor_inertia * acc - plant.motor_viscous * w - plant.motor_coulomb * np.tanh(w / FRICTION_SPEED)
    return torque, ts


def _strokes(rec: dict, min_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the steady strokes of the reversals, moving up and moving down."""
    w, _ = motion(rec)
    rev = rec["phase"] == "reversals"
    return rev & (w > min_speed), rev & (w < -min_speed)


def play_from_load(rec: dict, ts: np.ndarray, min_speed: float, stiffness: float) -> dict:
    """Moving up the gear bears on one flank, moving down on the other (the load's friction holds
    it there): the play is the difference of motor − load between the two, less the twist's."""
    if rec["load"] is None:
        return {}
    d = smooth(rec["motor"] - rec["load"], rec["t"])
    up, down = _strokes(rec, min_speed)
    if up.sum() < 20 or down.sum() < 20:
        raise IdentificationError("too few steady stroke samples for the load-encoder play")
    twist = (np.median(ts[up]) - np.median(ts[down])) / stiffness
    return {"play": float(abs(np.median(d[up]) - np.median(d[down]) - twist)),
            "flank_torque": float(0.5 * (np.median(ts[up]) - np.median(ts[down]))),
            "samples": int(up.sum() + down.sum())}


def stiffness_from_load(rec: dict, ts: np.ndarray, play: float, threshold: float) -> dict:
    """Over the sine, on a flank (|Ts| beyond the threshold): motor − load ∓ play/2 = a + Ts/ks."""
    if rec["load"] is None:
        return {}
    d = smooth(rec["motor"] - rec["load"], rec["t"])
    sel = (rec["phase"] == "sine") & (np.abs(ts) > threshold)
    if sel.sum() < 20:
        return {"stiffness": None, "note": "the sine did not load the gear beyond the threshold"}
    y = d[sel] - np.sign(ts[sel]) * play / 2.0
    X = np.column_stack([np.ones(sel.sum()), ts[sel]])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return {"stiffness": float(1.0 / coef[1]) if coef[1] > 0 else None, "samples": int(sel.sum())}


def play_from_motor(rec: dict, ts: np.ndarray, min_speed: float, stiffness: float, dwell: float = 0.05) -> dict:
    """The motor's travel across each crossing of the slow reversals, from the last sample on one
    flank to the first on the other. A flank is half the strokes' shaft torque, held `dwell` s."""
    up, down = _strokes(rec, min_speed)
    if up.sum() < 20 or down.sum() < 20:
        raise IdentificationError("too few steady stroke samples for the motor-side play")
    threshold = 0.25 * (np.median(ts[up]) - np.median(ts[down]))
    if threshold <= 0.0:
        raise IdentificationError("the strokes' shaft torque does not follow the motion: no flank to measure from")
    rev = np.flatnonzero(rec["phase"] == "reversals")
    t, motor = rec["t"], rec["motor"]
    plays, side, last_i, since, candidate = [], 0, None, None, 0
    for i in rev:
        s = 1 if ts[i] > threshold else -1 if ts[i] < -threshold else 0
        if s != candidate:
            candidate, since = s, i
        if not s or t[i] - t[since] < dwell:
            if side and s == side:
                last_i = i
            continue
        if side and s != side and last_i is not None:
            travel = motor[since] - motor[last_i] - (ts[since] - ts[last_i]) / stiffness
            plays.append(abs(travel))
        side, last_i = s, i
    if len(plays) < 2:
        raise IdentificationError(f"only {len(plays)} gap crossings in the reversals: more reversals or a "
                                  "larger amplitude are needed")
    return {"play": float(np.median(plays)), "crossings": len(plays), "spread": float(np.ptp(plays)),
            "flank_threshold": float(threshold)}


def inertia(rec: dict, torque: np.ndarray, ts: np.ndarray, threshold: float) -> dict:
    """Over the sine. With a load encoder: T = Jm·θ̈m + Jl·θ̈l + c·ω + F·sgn ω + k·θ + b gives
    both inertias (the gap does not matter: each mass is accelerated by what acts on it). Without:
    the samples in contact (|Ts| beyond the threshold), T = J·θ̈ + ..., J the total inertia."""
    sel = rec["phase"] == "sine"
    if sel.sum() < 50:
        raise IdentificationError("too few samples in the sine for the inertia fit")
    t = rec["t"]
    w, acc = motion(rec)
    cols = [acc]
    if rec["load"] is not None:
        wl = np.gradient(smooth(rec["load"], t), t)
        cols.append(np.gradient(smooth(wl, t), t))
    else:
        sel = sel & (np.abs(ts) > threshold)
        if sel.sum() < 50:
            raise IdentificationError("too few samples in contact in the sine for the inertia fit")
    X = np.column_stack([c[sel] for c in cols] + [w[sel], np.tanh(w[sel] / FRICTION_SPEED), rec["motor"][sel],
                                                   np.ones(sel.sum())])
    coef, *_ = np.linalg.lstsq(X, torque[sel], rcond=None)
    fit = X @ coef
    out = {"fit_rms": float(np.sqrt(np.mean((torque[sel] - fit) ** 2)))}
    if rec["load"] is not None:
        out.update(motor_inertia=float(coef[0]), load_inertia=float(coef[1]), total_inertia=float(coef[0] + coef[1]))
    else:
        out["total_inertia"] = float(coef[0])
    return out


def estimate(rec: dict, axis_cfg, threshold: float, min_speed: float) -> dict:
    plant, drive = axis_cfg.plant, axis_cfg.drive
    torque, ts = shaft_torque(rec, plant, drive)
    out = {"threshold": threshold}
    w_min = 0.5 * min_speed
    load = play_from_load(rec, ts, w_min, plant.shaft.stiffness)
    if load:
        load.update(stiffness_from_load(rec, ts, load["play"], threshold))
        out["load_encoder"] = load
    ks = load.get("stiffness") or plant.shaft.stiffness
    out["motor_side"] = play_from_motor(rec, ts, w_min, ks)
    out["inertia"] = inertia(rec, torque, ts, threshold)
    return out
