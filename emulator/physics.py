"""The emulated drive's physics in one compiled kernel: torque loop, shaft, two masses, load.

This is the one definition of the emulator's mechanics (docs/algorithms.md §1):

    Jm·ω̇m = Tm − cm·ωm − Fm·sgn(ωm) − Ts + Tbrake      (the holding brake is on the motor)
    Jl·ω̇l = Ts − cl·ωl − Fl·sgn(ωl) − Td(t) − Tg(θl) − Tstop(θl, ωl)

integrated by semi-implicit Euler on the emulator's fixed grid, with the drive's torque loop
(dead time at the frame arrivals, first-order lag, peak saturation) in front. Coulomb friction
uses a smooth sign tanh(ω/ω_ε) so the integration has no chattering at rest. The shaft is one of
four models (SHAFT_MODELS). The motor has a holding brake, the load end stops.

The kernel is compiled with numba when it is installed (a sub-step costs ~0.03 µs instead of
~8 µs of Python); without numba the very same functions run as Python. State and parameters are
float arrays indexed by the names below, so a plant, its actuator and its brake are views on
them (emulator.plant, emulator.actuator).
"""

from __future__ import annotations

import math

import numpy as np

from emulator.compiled import njit
from gateway.mechanics import gravity

crank_torque = njit(cache=True)(gravity.crank_torque)  # the gateway's own formula, compiled

COULOMB_SPEED = 1e-3  # rad/s, ω_ε of the smooth Coulomb sign

# ----------------------------------------------------------------------------- plant state
THETA_M, OMEGA_M, THETA_L, OMEGA_L, TIME, SHAFT_TORQUE, LOAD_TORQUE, MOTOR_ACCEL, LOAD_ACCEL, TIME_IN_GAP, \
    SIDE, GAP_E, GAP_POSITION, IN_CONTACT, STOP_TORQUE, BRAKE_TORQUE, BRAKE_STUCK, IN_STOP, IMPACTS, \
    IMPACT_SPEED = range(20)
PLANT_STATE = 20

# plant parameters
JM, JL, CM, CL, FM, FL, KS, CS, ALPHA, MODEL, W, CRANK_OFFSET, BALANCE, SPRING_RATE, \
    STOP_MIN, STOP_MAX, STOP_STIFFNESS, STOP_DAMPING, BRAKE_HOLDING = range(19)
PLANT_PARAMS = 19

SPRING_DAMPER, DEAD_ZONE, PHYSICAL, ELASTO_BACKLASH = 0, 1, 2, 3
SHAFT_MODELS = {"dead_zone": DEAD_ZONE, "physical": PHYSICAL, "elasto_backlash": ELASTO_BACKLASH}

# actuator state and parameters
ACT_TORQUE, ACT_REFERENCE, ACT_SATURATED = range(3)
ACT_STATE = 3
ACT_LAG, ACT_PEAK = range(2)
ACT_PARAMS = 2


def plant_state() -> np.ndarray:
    return np.zeros(PLANT_STATE)


# ----------------------------------------------------------------------------- the shaft
@njit(cache=True)
def shaft_torque(x, p, theta_d, omega_d, h):
    """Ts through the shaft, updating its contact state (SIDE, GAP_E, GAP_POSITION, IN_CONTACT)."""
    model = p[MODEL]
    ks, cs, a = p[KS], p[CS], p[ALPHA]
    if model == SPRING_DAMPER:  # no play: pushing and pulling
        return ks * theta_d + cs * omega_d
    if model == DEAD_ZONE:  # Ts = ks·D(θd) (+ cs·θ̇d in contact); damping can pull across the gap
        if theta_d > a:
            x[IN_CONTACT], x[GAP_POSITION] = 1.0, a
            return ks * (theta_d - a) + cs * omega_d
        if theta_d < -a:
            x[IN_CONTACT], x[GAP_POSITION] = 1.0, -a
            return ks * (theta_d + a) + cs * omega_d
        x[IN_CONTACT], x[GAP_POSITION] = 0.0, theta_d
        return 0.0
    if model == PHYSICAL:
        # Nordin-Gutman exact backlash: a gap state θb in [−α, α]. Inside the gap the twist
        # e = θd − θb relaxes as ė = −(ks/cs)·e, integrated exactly; the shaft only ever pushes.
        side = x[SIDE]
        if side > 0.0:
            tc = ks * (theta_d - a) + cs * omega_d
            if tc >= 0.0:
                return tc
            x[SIDE], x[GAP_E], x[IN_CONTACT] = 0.0, theta_d - a, 0.0
        elif side < 0.0:
            tc = ks * (theta_d + a) + cs * omega_d
            if tc <= 0.0:
                return tc
            x[SIDE], x[GAP_E], x[IN_CONTACT] = 0.0, theta_d + a, 0.0
        else:
            x[GAP_E] = x[GAP_E] * math.exp(-ks / cs * h) if cs > 0.0 else 0.0
        theta_b = theta_d - x[GAP_E]
        if theta_b > a:
            x[SIDE], x[GAP_POSITION], x[IN_CONTACT] = 1.0, a, 1.0
            return max(0.0, ks * (theta_d - a) + cs * omega_d)
        if theta_b < -a:
            x[SIDE], x[GAP_POSITION], x[IN_CONTACT] = -1.0, -a, 1.0
            return min(0.0, ks * (theta_d + a) + cs * omega_d)
        x[GAP_POSITION] = theta_b
        return 0.0
    # ELASTO_BACKLASH (Modelica): damping limited so that contact torque starts at zero and never pulls
    if theta_d > a:
        tc, td = ks * (theta_d - a), cs * omega_d
        tau = max(0.0, tc + min(tc, td))
        x[GAP_POSITION] = a
    elif theta_d < -a:
        tc, td = ks * (theta_d + a), cs * omega_d
        tau = min(0.0, tc + max(tc, td))
        x[GAP_POSITION] = -a
    else:
        tau = 0.0
        x[GAP_POSITION] = theta_d
    x[IN_CONTACT] = 1.0 if tau != 0.0 else 0.0
    return tau


@njit(cache=True)
def shaft_reset(x, p, theta_d):
    """Put the shaft at rest at this twist."""
    model, a = p[MODEL], p[ALPHA]
    if model == SPRING_DAMPER:
        x[IN_CONTACT], x[GAP_POSITION] = 1.0, 0.0
        return
    x[SIDE] = 1.0 if theta_d > a else -1.0 if theta_d < -a else 0.0
    x[IN_CONTACT] = 1.0 if x[SIDE] != 0.0 else 0.0
    x[GAP_POSITION] = max(-a, min(a, theta_d))
    x[GAP_E] = 0.0
    if model == ELASTO_BACKLASH:
        shaft_torque(x, p, theta_d, 0.0, 0.0)


@njit(cache=True)
def shaft_potential(x, p, theta_d):
    """Energy stored in the shaft, J."""
    model, ks, a = p[MODEL], p[KS], p[ALPHA]
    if model == SPRING_DAMPER:
        return 0.5 * ks * theta_d * theta_d
    if model == PHYSICAL:
        phi = theta_d - x[GAP_POSITION] if x[SIDE] != 0.0 else x[GAP_E]
        return 0.5 * ks * phi * phi
    phi = theta_d - a if theta_d > a else theta_d + a if theta_d < -a else 0.0
    return 0.5 * ks * phi * phi


# ------------------------------------------------------------------------------ the load
@njit(cache=True)
def load_torque(p, steps, sines, t, theta):
    """Td(t) + Tg(θl): torque opposing positive load motion, N·m."""
    total = 0.0
    for k in range(steps.shape[0]):
        if steps[k, 0] <= t < steps[k, 1]:
            total += steps[k, 2]
    for k in range(sines.shape[0]):
        if t >= sines[k, 0]:
            total += sines[k, 1] * math.sin(sines[k, 2] * (t - sines[k, 0]) + sines[k, 3])
    return total + crank_torque(p[W], p[CRANK_OFFSET], p[BALANCE], p[SPRING_RATE], theta)


# --------------------------------------------------------------------- one plant sub-step
@njit(cache=True)
def brake_torque(x, hold, net, wm):
    """The holding brake's torque on the motor, given the net torque `net` on it without the
    brake: it holds a motor at rest while |net| ≤ hold (stuck), and slips at −hold·sgn(ωm)."""
    if x[BRAKE_STUCK] != 0.0 or wm == 0.0:
        if abs(net) <= hold:
            x[BRAKE_STUCK] = 1.0
            return -net
        x[BRAKE_STUCK] = 0.0
        return -hold if net > 0.0 else hold
    return -hold if wm > 0.0 else hold


@njit(cache=True)
def end_stop_torque(x, p, theta, omega):
    """The end stops' torque on the load (opposing positive motion), a stiff damped contact that
    only pushes; an impact's speed is recorded as the stop is entered."""
    if theta > p[STOP_MAX]:
        torque = max(0.0, p[STOP_STIFFNESS] * (theta - p[STOP_MAX]) + p[STOP_DAMPING] * omega)
    elif theta < p[STOP_MIN]:
        torque = min(0.0, p[STOP_STIFFNESS] * (theta - p[STOP_MIN]) + p[STOP_DAMPING] * omega)
    else:
        x[IN_STOP] = 0.0
        return 0.0
    if x[IN_STOP] == 0.0:
        x[IN_STOP] = 1.0
        x[IMPACTS] += 1.0
        x[IMPACT_SPEED] = max(x[IMPACT_SPEED], abs(omega))
    return torque


@njit(cache=True)
def plant_step(x, p, steps, sines, h, motor_torque, brake_on, contacts, n_contacts):
    """Advance the plant by h with the motor torque Tm (and the brake applied if brake_on); a
    new contact is written to `contacts` at row `n_contacts` (time, closing speed). Returns the
    new number of contacts."""
    wm, wl = x[OMEGA_M], x[OMEGA_L]
    was_in_contact = x[IN_CONTACT]
    ts = shaft_torque(x, p, x[THETA_M] - x[THETA_L], wm - wl, h)
    t = x[TIME] + h
    tl = load_torque(p, steps, sines, t, x[THETA_L])
    fm = p[FM] * math.tanh(wm / COULOMB_SPEED) if p[FM] != 0.0 else 0.0
    fl = p[FL] * math.tanh(wl / COULOMB_SPEED) if p[FL] != 0.0 else 0.0
    net = motor_torque - p[CM] * wm - fm - ts
    tb = 0.0
    hold = p[BRAKE_HOLDING]
    if brake_on and hold > 0.0:
        tb = brake_torque(x, hold, net, wm)
    else:
        x[BRAKE_STUCK] = 0.0
    tstop = end_stop_torque(x, p, x[THETA_L], wl)
    am = (net + tb) / p[JM]
    al = (ts - p[CL] * wl - fl - tl - tstop) / p[JL]
    wm_next = wm + h * am
    if tb != 0.0 and x[BRAKE_STUCK] == 0.0 and wm_next * wm < 0.0 and abs(net) <= hold:
        wm_next, x[BRAKE_STUCK] = 0.0, 1.0  # the brake stopped the motor within the step: it holds
        am = -wm / h
    wm = wm_next
    wl += h * al
    x[OMEGA_M], x[OMEGA_L] = wm, wl
    x[THETA_M] += h * wm
    x[THETA_L] += h * wl
    x[SHAFT_TORQUE], x[LOAD_TORQUE] = ts, tl
    x[BRAKE_TORQUE], x[STOP_TORQUE] = tb, tstop
    x[MOTOR_ACCEL], x[LOAD_ACCEL] = am, al
    x[TIME] = t
    if x[IN_CONTACT] != 0.0:
        if was_in_contact == 0.0 and n_contacts < contacts.shape[0]:
            contacts[n_contacts, 0], contacts[n_contacts, 1] = t, abs(wm - wl)
            n_contacts += 1
    else:
        x[TIME_IN_GAP] += h
    return n_contacts


# ---------------------------------------------------------------- the drive over many steps
@njit(cache=True)
def _lag_factor(lag, part, h, decay):
    """exp(−part/te), the lag's factor over `part` seconds (`decay` is the one over a whole step h)."""
    if part == h:
        return decay
    return math.exp(-part / lag)


@njit(cache=True)
def advance(x, p, steps, sines, a, ap, pending, n_pending, enabled, brake_on, first_step, n_steps, h, decay,
            contacts):
    """The drive over `n_steps` sub-steps of h on the core's grid (the first ends at
    (first_step + 1)·h): its torque loop takes each pending (time, reference) at its time (pending
    is sorted): a reference whose time falls inside a step splits the step there, the old reference
    acting before it and the new one after; the plant steps (braked if brake_on) with the lag's
    exact mean torque over each part, so the torque's impulse is exact. Returns (references
    taken, contacts written)."""
    taken = 0
    n_contacts = 0
    lag, peak = ap[ACT_LAG], ap[ACT_PEAK]
    for i in range(n_steps):
        if not enabled:
            n_contacts = plant_step(x, p, steps, sines, h, 0.0, brake_on, contacts, n_contacts)
            continue
        t_end = (first_step + i + 1) * h
        t_now = t_end - h
        while True:
            due = taken < n_pending and pending[taken, 0] <= t_end + 1e-12
            # the part of the step the present reference still acts on: up to the next one's time
            until = min(pending[taken, 0], t_end) if due else t_end
            part = until - t_now
            if part > 1e-12 * h:  # (a reference due at or before t_now acts at once)
                if lag <= 0.0:
                    a[ACT_TORQUE] = tm = a[ACT_REFERENCE]
                else:  # the lag's exact course over the part: its end value, and its mean for the plant
                    f = _lag_factor(lag, part, h, decay)
                    gap = a[ACT_TORQUE] - a[ACT_REFERENCE]
                    a[ACT_TORQUE] = a[ACT_REFERENCE] + gap * f
                    tm = a[ACT_REFERENCE] + gap * (1.0 - f) * lag / part
                n_contacts = plant_step(x, p, steps, sines, part, tm, brake_on, contacts, n_contacts)
                t_now = until
            if not due:
                break
            ref = pending[taken, 1]
            a[ACT_SATURATED] = 1.0 if abs(ref) > peak else 0.0
            a[ACT_REFERENCE] = max(-peak, min(peak, ref))
            taken += 1
    return taken, n_contacts
