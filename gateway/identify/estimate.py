"""The identification's estimates from the recorded samples. Sans-I/O: arrays in, figures out.

Per cycle the routine records the motor position and speed, the load position (where there is
a load encoder), the commanded torque and the phase. The drive's torque is the command through
its delay and lag; the shaft torque is that less the motor's inertia and friction torques
(the configured motor model): Ts = T − Jm·ω̇m − cm·ωm − Fm·sgn ωm.

- From the motor side only: each stroke leaves one flank from rest, the load standing still, and
  crosses the gap at constant speed; where the loop's torque steps up by the load's friction it
  has met the other flank. The motor's travel in between, less the twists (over the configured
  ks: they are small beside the play), is the play; the median over the strokes is taken.
- From the load encoder: motor − load while the strokes push the load up, against while they
  push it down, less the twist of the load's friction (measured on the motor side) on each
  flank. Over the sine, on a flank, a line through the twist against the load-side shaft torque
  (from the inertia fit) gives the stiffness.
- Inertias: over the sine, the torque balance of the whole axis (with a load encoder both
  inertias; without, in contact, the total), every term through the same zero-phase low-pass
  so the filter leaves the balance exact, the positions taken as one cycle old.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import median_filter
from scipy.signal import butter, filtfilt

from gateway.identify.excitation import DWELL, STROKE, STROKE_PHASES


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


def shaft_torque(rec: dict, plant, drive) -> np.ndarray:
    """The motor-side shaft torque estimate per sample: the applied torque less the motor model's
    inertia and friction torques, all smoothed alike."""
    t = rec["t"]
    torque = smooth(applied_torque(t, rec["torque"], drive.delay, drive.lag), t)
    w, acc = motion(rec)
    # Coulomb friction through a smooth sign: at a reversal the speed's sign is noise
    return torque - plant.motor_inertia * acc - plant.motor_viscous * w - plant.motor_coulomb * np.tanh(w / FRICTION_SPEED)


def _pushing(rec: dict, min_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the strokes' samples where the motor pushes the load along, up and down (both move
    the same way: the gear bears on a flank, not crossing the gap)."""
    t = rec["t"]
    w, _ = motion(rec)
    wl = np.gradient(smooth(rec["load"], t), t)
    strokes = np.isin(rec["phase"], STROKE_PHASES)
    return (strokes & (w > min_speed) & (wl > min_speed)), (strokes & (w < -min_speed) & (wl < -min_speed))


def play_from_load(rec: dict, ts: np.ndarray, min_speed: float, stiffness: float,
                   push_torque: float | None = None) -> dict:
    """Pushing the load up the gear bears on one flank, pushing it down on the other: the play is the
    difference of motor − load between the two, less the twists. The shaft torque while pushing is
    `push_torque` where the motor side measured it (the load's friction, the step of the loop's
    torque on meeting the flank: no motor model in it), else the motor-side estimate `ts`."""
    if rec["load"] is None:
        return {}
    d = smooth(rec["motor"] - rec["load"], rec["t"])
    up, down = _pushing(rec, min_speed)
    if up.sum() < 20 or down.sum() < 20:
        raise IdentificationError("too few steady stroke samples for the load-encoder play")
    flank = push_torque if push_torque is not None else 0.5 * float(np.median(ts[up]) - np.median(ts[down]))
    return {"play": float(abs(np.median(d[up]) - np.median(d[down])) - 2.0 * flank / stiffness),
            "flank_torque": flank, "samples": int(up.sum() + down.sum())}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of True."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return list(zip(edges[::2], edges[1::2]))


def _step(y: np.ndarray) -> int:
    """Where a two-level fit of y puts its step (least squares over every split)."""
    n = len(y)
    c, c2 = np.cumsum(y), np.cumsum(y * y)
    k = np.arange(MIN_LEVEL_SAMPLES, n - MIN_LEVEL_SAMPLES + 1)
    left, right = c[k - 1], c[-1] - c[k - 1]
    sse = c2[-1] - left * left / k - right * right / (n - k)
    return int(k[np.argmin(sse)])


MIN_LEVEL_SAMPLES = 5
START_TRANSIENT = 0.15  # s after a stroke sets off: the loop's integral swings from holding to driving
GAP_WINDOW = 0.06  # s before the step: the torque of the motor running alone
FLANK_DELAY = 0.1  # s after the step: the torque pushing the load, once the impact has rung out
ONSET = 0.15  # of the step: the first rise of the torque is where the flank was met
HELD = 0.8  # of the samples after a step must stay above its middle: a flank pushed along, not noise
ONSET_PASSES = 8  # where the torque rises slowly onto the flank (a load with much friction), the gap's
# window is moved back to before the rise's foot, at most this many times
FOOT = 0.05  # of the step: above the gap's level by this, the torque has left it


def motor_crossings(rec: dict) -> list[tuple[float, float, float]]:
    """The strokes that crossed the gap from rest, each as (the motor's travel from its rest to the
    onset of the step, the previous stroke's step, this stroke's step), the steps in N·m.

    Each stroke sets off from a dwell with the load at rest on the flank it was pushed along.
    Crossing the gap at constant speed the loop drives the motor alone; meeting the other flank
    it must push the load too, and the torque steps up by the load's friction. The onset of that
    step (the last sample before it rises `ONSET` of the way) is where the flank was met. Against a
    load whose friction holds it while the loop's torque builds up, the rise is slow: the gap's
    level is then taken before the rise's foot, not on it. Neither
    the motor's inertia nor its friction enter: only torque levels within one stroke and the
    motor's own positions."""
    t, x, torque, phase = rec["t"], rec["motor"], rec["torque"], rec["phase"]
    dt = float(np.median(np.diff(t)))
    skip, before, after = (int(round(s / dt)) for s in (START_TRANSIENT, GAP_WINDOW, FLANK_DELAY))
    dwell = phase == DWELL
    crossings, previous = [], None
    for a, b in _runs(phase == STROKE):
        rest = a > 0 and dwell[a - 1]
        x0 = float(np.median(x[max(0, a - before):a]))
        direction = 1.0 if x[b - 1] > x0 else -1.0
        # the stroke's torque in its own direction, spikes of the loop's quantisation filtered out
        y = median_filter(direction * torque[a + skip:b], size=9, mode="nearest")
        if len(y) < 2 * MIN_LEVEL_SAMPLES + after:
            raise IdentificationError("the strokes are too short to measure the motor-side play: a larger "
                                      "--amplitude is needed")
        k = _step(y[:len(y) - after // 2])
        flank = float(np.median(y[k + after:])) if k + after < len(y) else math.nan
        gap, step, end = math.nan, math.nan, max(1, k - before // 6)  # the gap's window ends here
        for _ in range(ONSET_PASSES):
            gap = float(np.median(y[max(0, end - before + before // 6):end]))
            step = flank - gap
            if not step > 0.0:
                break
            rise = max(0, k - before) + int(np.argmax(y[max(0, k - before):] > gap + 0.5 * step))
            below = np.flatnonzero(y[:rise] < gap + FOOT * step)
            foot = int(below[-1]) + 1 if len(below) else rise
            if foot >= end:
                break  # the window lies before the rise's foot: its level is the gap's
            end = max(1, foot)  # the window held the foot of a slow rise: take it earlier
        held = float(np.mean(y[k + after:] > gap + 0.5 * step)) if step > 0.0 else 0.0
        if not held >= HELD:
            previous = None  # no flank met, or the load never stood still: this stroke tells nothing
            continue
        below = np.flatnonzero(y[:rise] < gap + ONSET * step)
        onset = a + skip + (int(below[-1]) + 1 if len(below) else rise)
        if rest and previous is not None:
            crossings.append((direction * float(x[onset] - x0), previous, step))
        previous = step
    if len(crossings) < 2:
        raise IdentificationError(f"only {len(crossings)} strokes met the other flank from rest: more reversals, "
                                  "a larger --amplitude, or a start where the load's weight does not hold it on "
                                  "one flank are needed")
    return crossings


def play_from_motor(crossings: list[tuple[float, float, float]], stiffness: float) -> dict:
    """The play from the motor side: each crossing's travel less two twists over ks, the one the
    flank held at rest (half of the previous stroke's step: the dwell lets part of it go) and the
    one at the onset (`ONSET` of the step); the median over the crossings."""
    plays = [travel - (0.5 * previous + ONSET * step) / stiffness for travel, previous, step in crossings]
    return {"play": float(np.median(plays)), "crossings": len(plays), "spread": float(np.ptp(plays)),
            "load_friction_torque": float(np.median([step for _, _, step in crossings]))}


FIT_CUTOFF = 20.0  # Hz: the zero-phase low-pass every term of the sine's fit goes through alike
FIT_EDGE = 0.1  # s at each end of the sine left out of the fit (the filter's own start and end)
STIFFNESS_RELATIVE = 0.15  # of the sine's largest shaft torque: the flank samples the stiffness fit takes


def _sine_fit_terms(rec: dict, drive) -> tuple[slice, dict]:
    """The sine's samples (less FIT_EDGE at each end) and every term of the balance over them, each
    through the same zero-phase low-pass, so that filtering leaves the linear balance exact: the
    applied torque (the command through the drive's delay and lag, taken one cycle earlier: the
    positions a cycle holds were sampled at the SYNC before it) and the positions' speeds and
    accelerations by plain differences."""
    t = rec["t"]
    idx = np.flatnonzero(rec["phase"] == "sine")
    dt = float(np.median(np.diff(t)))
    edge = int(round(FIT_EDGE / dt))
    if len(idx) < 2 * edge + 50:
        raise IdentificationError("too few samples in the sine for the inertia fit")
    b, a = butter(2, min(0.9, 2.0 * FIT_CUTOFF * dt))
    low = lambda x: filtfilt(b, a, x)  # noqa: E731
    torque = np.interp(t - dt, t, applied_torque(t, rec["torque"], drive.delay, drive.lag))
    terms = {"torque": low(torque)}
    for side in ("motor", "load"):
        x = rec[side]
        if x is None:
            continue
        w = np.gradient(x, t)
        terms[f"{side}_acceleration"] = low(np.gradient(w, t))
        speed = low(w)
        terms[f"{side}_speed"] = speed
        terms[f"{side}_sign"] = low(np.tanh(speed / FRICTION_SPEED))
    if rec["load"] is not None:
        terms["twist"] = low(rec["motor"] - rec["load"])
    window = slice(int(idx[0]) + edge, int(idx[-1]) + 1 - edge)
    return window, {k: v[window] for k, v in terms.items()}


def dynamics(rec: dict, drive, ts: np.ndarray, threshold: float) -> tuple[dict, tuple | None]:
    """Over the sine. With a load encoder the balance of the whole axis,
    T = Jm·θ̈m + Jl·θ̈l + cm·ωm + cl·ωl + Fm·sgn ωm + Fl·sgn ωl + b,
    gives both inertias (the gap does not matter: each mass is accelerated by what acts on it),
    and its load side (Jl·θ̈l + cl·ωl + Fl·sgn ωl + b) the shaft torque. Without: the samples
    in contact (|Ts| of the motor-side estimate beyond the threshold), T = J·θ̈m + c·ωm +
    F·sgn ωm + b, J the total inertia (rough: the shaft is not rigid). No term in the position:
    on a sine it is the acceleration's twin (θ̈ = −ω²·θ) and would trade with the inertia; the
    weight's and the springs' stiffness about the start is small beside J·ω² (441 N·m/rad
    against 36,000 on the default machine at 4 Hz). Returns the figures and, with a
    load encoder, (shaft torque, twist) over the sine for the stiffness."""
    window, f = _sine_fit_terms(rec, drive)
    ones = np.ones_like(f["torque"])
    if rec["load"] is not None:
        names = ["motor_acceleration", "load_acceleration", "motor_speed", "load_speed", "motor_sign", "load_sign"]
        sel = np.ones(len(ones), dtype=bool)
    else:
        names = ["motor_acceleration", "motor_speed", "motor_sign"]
        sel = np.abs(ts[window]) > threshold
        if sel.sum() < 50:
            raise IdentificationError("too few samples in contact in the sine for the inertia fit")
    X = np.column_stack([f[n][sel] for n in names] + [ones[sel]])
    coef, *_ = np.linalg.lstsq(X, f["torque"][sel], rcond=None)
    out = {"fit_rms": float(np.sqrt(np.mean((f["torque"][sel] - X @ coef) ** 2)))}
    if rec["load"] is None:
        out["total_inertia"] = float(coef[0])
        return out, None
    out.update(motor_inertia=float(coef[0]), load_inertia=float(coef[1]), total_inertia=float(coef[0] + coef[1]))
    load_side = [1, 3, 5, 6]  # Jl·θ̈l + cl·ωl + Fl·sgn ωl + b
    return out, (X[:, load_side] @ coef[load_side], f["twist"])


def stiffness_from_load(flank: tuple, play: float, threshold: float) -> dict:
    """Over the sine, on a flank (the load-side shaft torque beyond the threshold and a share of
    its largest): motor − load ∓ play/2 = a + Ts/ks."""
    ts, twist = flank
    sel = np.abs(ts) > max(threshold, STIFFNESS_RELATIVE * float(np.max(np.abs(ts))))
    if sel.sum() < 20:
        return {"stiffness": None, "note": "the sine did not load the gear beyond the threshold"}
    y = twist[sel] - np.sign(ts[sel]) * play / 2.0
    X = np.column_stack([np.ones(sel.sum()), ts[sel]])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return {"stiffness": float(1.0 / coef[1]) if coef[1] > 0 else None, "samples": int(sel.sum())}


def estimate(rec: dict, axis_cfg, threshold: float, min_speed: float) -> dict:
    """Every figure of one recording. The twists the plays are corrected by take the configured
    stiffness first; with a load encoder the stiffness the sine gives then replaces it, once."""
    plant, drive = axis_cfg.plant, axis_cfg.drive
    ts = shaft_torque(rec, plant, drive)
    fit, flank = dynamics(rec, drive, ts, threshold)
    try:
        crossings, failed = motor_crossings(rec), None
    except IdentificationError as exc:
        if rec["load"] is None:
            raise
        crossings, failed = None, {"error": str(exc)}
    ks, load = plant.shaft.stiffness, {}
    for _ in range(2):
        motor = play_from_motor(crossings, ks) if crossings is not None else failed
        load = play_from_load(rec, ts, 0.5 * min_speed, ks, motor.get("load_friction_torque"))
        if flank is None:
            break
        load.update(stiffness_from_load(flank, load["play"], threshold))
        if not load.get("stiffness"):
            break
        ks = load["stiffness"]
    if "load_friction_torque" in motor:  # the strokes push the load at min_speed: less its viscous friction there
        motor["load_coulomb"] = max(0.0, motor["load_friction_torque"] - plant.load_viscous * min_speed)
    out = {"threshold": threshold, "motor_side": motor, "inertia": fit}
    if load:
        out["load_encoder"] = load
    return out
