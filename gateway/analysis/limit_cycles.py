"""Describing-function prediction of limit cycles (docs/algorithms.md §5).

Dead zone (the shaft): θd = −H(s)·Ts with Ts = N(A)·θd, N real. A cycle is predicted at each ω
where Im H(jω) = 0 and Re H(jω) < −1/ks, with amplitude A (of θd) solving N(A) = −1/Re H(jω).
Play type (friction-dominated backlash inside a position loop closed on the load): the complex
describing function of python-control's friction_backlash_nonlinearity, L(jω)·N(A) = −1.

Stability (Loeb's criterion, by perturbation): with the delay replaced by a Padé approximant,
the closed loop 1 + N·H = 0 has a root pair near ±jω at N(A); the cycle is stable when that root
moves into the left half plane for A a little larger (and right for a little smaller).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gateway.analysis.loop import Loop, P

OMEGA_MIN = 0.1  # rad/s


def dead_zone_gain(amplitude: float, half_gap: float, stiffness: float) -> float:
    """N(A) = k·[1 − (2/π)·(asin(α/A) + (α/A)·√(1 − (α/A)²))], 0 for A ≤ α."""
    if amplitude <= half_gap:
        return 0.0
    r = half_gap / amplitude
    return stiffness * (1.0 - 2.0 / math.pi * (math.asin(r) + r * math.sqrt(1.0 - r * r)))


@dataclass(frozen=True)
class Intersection:
    omega: float  # rad/s
    amplitude: float  # rad, of the nonlinearity's input (the twist θd for the shaft)
    stable: bool

    @property
    def hz(self) -> float:
        return self.omega / (2.0 * math.pi)

    def to_dict(self) -> dict:
        return {"omega": float(self.omega), "hz": float(self.hz), "amplitude": float(self.amplitude),
                "stable": bool(self.stable)}


def _bisect(f, lo: float, hi: float, iters: int = 100) -> float:
    flo = f(lo)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _phase_crossings(loop: Loop, omega_max: float) -> list[float]:
    """ω where Im H(jω) changes sign with Re H < 0."""
    grid = np.geomspace(OMEGA_MIN, omega_max, 20000)
    h = loop.response(grid)
    out = []
    for i in np.nonzero(np.signbit(h.imag[1:]) != np.signbit(h.imag[:-1]))[0]:
        w = _bisect(lambda x: loop.response(np.array([x]))[0].imag, grid[i], grid[i + 1])
        if loop.response(np.array([w]))[0].real < 0:
            out.append(w)
    return out


def _root_near(num, den, gain: complex, omega: float) -> complex:
    roots = np.roots(P.polyadd(den, gain * num)[::-1])
    return roots[np.argmin(np.abs(roots - 1j * omega))]


def _stable(num, den, gain_of, amplitude: float, omega: float) -> bool:
    """Loeb: the cycle is stable when the closed-loop root at jω moves left as the amplitude grows
    (a larger oscillation decays, a smaller one grows back)."""
    above = _root_near(num, den, gain_of(amplitude * 1.02), omega)
    below = _root_near(num, den, gain_of(amplitude * 0.98), omega)
    return above.real < below.real


def dead_zone_cycles(loop: Loop, half_gap: float, stiffness: float, omega_max: float) -> list[Intersection]:
    num, den = loop.polynomials()
    gain_of = lambda a: dead_zone_gain(a, half_gap, stiffness)  # noqa: E731
    out = []
    for w in _phase_crossings(loop, omega_max):
        n = -1.0 / loop.response(np.array([w]))[0].real
        if not 0.0 < n < stiffness:
            continue  # −1/N(A) never reaches this crossing
        a = _bisect(lambda x: gain_of(x) - n, half_gap * (1 + 1e-12), half_gap * 1e6)
        out.append(Intersection(w, a, _stable(num, den, gain_of, a, w)))
    return out


def play_loop_response(loop: Loop, omega) -> np.ndarray:
    """L(jω) = A(jω)·G(jω)/(Jm·jω + cm), exact delay: the linear part the play-type backlash sees."""
    en, ed = loop.actuated_controller((np.array([1.0]), np.array([1.0])))
    s = 1j * np.asarray(omega, float)
    return P.polyval(s, en) / P.polyval(s, ed) * np.exp(-loop.delay * s) / (loop.jm * s + loop.cm)


def play_cycles(loop: Loop, play: float, omega_max: float) -> list[Intersection]:
    """Play-type backlash in a position loop closed on the load: the load follows the motor
    through the play (light load, friction-dominated), L(s) = A(s)·G(s)/(Jm·s + cm) from load
    position to motor position, and L(jω)·N(A) = −1 with python-control's complex describing
    function of friction_backlash_nonlinearity."""
    import control  # python-control: friction_backlash_nonlinearity carries the describing function
    from scipy.optimize import least_squares

    from gateway.analysis.loop import pade

    nl = control.friction_backlash_nonlinearity(play)
    agn, agd = loop.actuated_controller(pade(loop.delay))
    num, den = agn, P.polymul(agd, np.array([loop.cm, loop.jm]))

    def response(w):
        return play_loop_response(loop, w)

    grid_w = np.geomspace(OMEGA_MIN, omega_max, 3000)
    grid_a = np.geomspace(play / 2 * 1.001, play * 1e3, 200)
    n_a = np.array([nl.describing_function(a) for a in grid_a])
    err = np.abs(np.outer(n_a, response(grid_w)) + 1.0)
    found: list[Intersection] = []
    lo = [math.log(OMEGA_MIN), math.log(play / 2 * 1.0001)]
    hi = [math.log(omega_max), math.log(play * 1e3)]
    for ia, iw in sorted(zip(*np.nonzero(err < 0.3)), key=lambda ij: err[ij])[:40]:
        def residual(x):
            v = response(math.exp(x[0])) * nl.describing_function(math.exp(x[1])) + 1.0
            return [v.real, v.imag]
        sol = least_squares(residual, [math.log(grid_w[iw]), math.log(grid_a[ia])], bounds=(lo, hi))
        if sol.cost > 1e-14:
            continue
        w, a = math.exp(sol.x[0]), math.exp(sol.x[1])
        if any(abs(w - f.omega) < 1e-3 * w and abs(a - f.amplitude) < 1e-3 * a for f in found):
            continue
        found.append(Intersection(w, a, _stable(num, den, nl.describing_function, a, w)))
    return sorted(found, key=lambda i: i.omega)
