"""The bench's motion library: what a flight simulator's motion software sends an axis.

Each motion is sampled once on a fine grid (position, velocity, acceleration, exact where the
motion has a closed form, integrated finely where it passes a filter) and played back by linear
interpolation, so a controller sees the derivatives it would get from a motion input's
feed-forward. Every motion starts at rest at zero and is faded in (or starts smoothly), so runs
begin in steady state.

Families (docs/algorithms.md, "The case library"):
- multisine: the bench's own cues (the default machine's front axis; 0.5 + 2.1 Hz);
- slow: sustained tilts, one sine of 0.05 to 0.2 Hz (the long pitch of an acceleration cue);
- turbulence: broadband, 0.3 to 5 Hz, equal acceleration per log-spaced component, random phases
  from a seed, scaled to an rms acceleration;
- washout: onsets (a smooth step of the commanded tilt) and the returns the motion software's
  second-order washout filter makes of them;
- tiny: motions whose amplitude is near the play, around a reversal of a slow motion.
"""

from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass, field

import numpy as np

from gateway.control.base import Reference

GRID = 0.0005  # s: the sampling of every motion (4 samples per cycle of a 500 Hz gateway)
FADE = 2.0  # s: the raised-cosine fade-in of the sine families


@dataclass(frozen=True)
class Motion:
    """One axis' reference, sampled on GRID from t = 0; held at its last sample after the end."""

    name: str
    family: str
    duration: float
    position: np.ndarray = field(repr=False)
    velocity: np.ndarray = field(repr=False)
    acceleration: np.ndarray = field(repr=False)
    summary: str = ""

    def __call__(self, t: float) -> Reference:
        x = t / GRID
        if x <= 0.0:
            return Reference(float(self.position[0]), float(self.velocity[0]), float(self.acceleration[0]))
        i = int(x)
        if i >= len(self.position) - 1:
            return Reference(float(self.position[-1]), 0.0, 0.0)
        f = x - i
        p, v, a = self.position, self.velocity, self.acceleration
        return Reference(p[i] + f * (p[i + 1] - p[i]), v[i] + f * (v[i + 1] - v[i]), a[i] + f * (a[i + 1] - a[i]))

    @property
    def peak_position(self) -> float:
        return float(np.max(np.abs(self.position)))


class MotionSource:
    """The gateway's reference source for a machine whose every axis follows one Motion (the bench
    runs one axis at a time)."""

    def __init__(self, motion: Motion):
        self.motion = motion

    def reference(self, axis: str, t: float) -> Reference:
        return self.motion(t)


class MotionFromArming:
    """A supervised machine's references (`before`, its Supervisor) until `armed_at` is set, then one
    Motion for every axis from that moment: the service's run on the motion itself, exact, to set
    beside the same run on the motion streamed."""

    def __init__(self, before, motion: Motion):
        self.before, self.motion = before, motion
        self.armed_at: float | None = None

    def reference(self, axis: str, t: float) -> Reference:
        return self.before.reference(axis, t) if self.armed_at is None else self.motion(t - self.armed_at)


class RoundedSource:
    """Another reference source with its position, velocity and acceleration each rounded to a
    quantum (rad, rad/s, rad/s²; 0 leaves it as it is): what a stream of scaled integers gives."""

    def __init__(self, source, quanta: tuple[float, float, float]):
        self.source, self.quanta = source, quanta

    def reference(self, axis: str, t: float) -> Reference:
        r = self.source.reference(axis, t)
        p, v, a = (round(x / q) * q if q > 0.0 else x
                   for x, q in zip((r.position, r.velocity, r.acceleration), self.quanta))
        return Reference(p, v, a)


def _grid(duration: float) -> np.ndarray:
    return np.arange(0.0, duration + GRID / 2, GRID)


def _faded_sines(t: np.ndarray, sines: list[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Σ a·(sin(ωt + φ) − sin φ) faded in over FADE s by a quintic smooth step, with exact derivatives."""
    s = np.zeros_like(t)
    ds = np.zeros_like(t)
    dds = np.zeros_like(t)
    for a, hz, ph in sines:
        w = 2.0 * math.pi * hz
        x = w * t + ph
        s += a * (np.sin(x) - math.sin(ph))
        ds += a * w * np.cos(x)
        dds -= a * w * w * np.sin(x)
    f, df, ddf = _smooth_step(t, 0.0, FADE)  # C²: no step of acceleration where the fade ends
    return f * s, df * s + f * ds, ddf * s + 2.0 * df * ds + f * dds


def multisine(name: str, sines: list[tuple[float, float, float]], duration: float = 10.0, family: str = "multisine",
              summary: str = "") -> Motion:
    t = _grid(duration)
    p, v, a = _faded_sines(t, sines)
    text = summary or " + ".join(f"{1e3 * amp:.0f} mrad at {hz:.3g} Hz" for amp, hz, _ in sines)
    return Motion(name, family, duration, p, v, a, text)


def slow(hz: float, amplitude: float) -> Motion:
    """A sustained tilt: one slow sine, long enough for a full period after the fade (≥ 10 s)."""
    duration = max(10.0, FADE + 1.0 / hz + 1.0)
    return multisine(f"slow-{hz:g}Hz", [(amplitude, hz, 0.0)], duration, family="slow",
                     summary=f"sustained tilt, {1e3 * amplitude:.0f} mrad at {hz:g} Hz")


def turbulence(seed: int, accel_rms: float, *, low: float = 0.3, high: float = 5.0, components: int = 12,
               duration: float = 10.0, max_position: float = 0.18) -> Motion:
    """Broadband turbulence: `components` log-spaced sines from low to high Hz whose acceleration
    amplitude grows as √f (the washed-out spectrum a motion system passes: little stroke at the
    low end, the buffets at the high end), phases drawn from the seed; the sum scaled to accel_rms
    (rad/s²), or down to max_position where that would take it beyond (the name gives the rms
    it has)."""
    rng = random.Random(seed)
    freqs = np.geomspace(low, high, components)
    phases = [rng.uniform(0.0, 2.0 * math.pi) for _ in freqs]
    unit = [(math.sqrt(f) / (2.0 * math.pi * f) ** 2, float(f), ph) for f, ph in zip(freqs, phases)]
    t = _grid(duration)
    _, _, a = _faded_sines(t, unit)
    scale = accel_rms / float(np.sqrt(np.mean(a[t >= FADE] ** 2)))
    p, _, _ = _faded_sines(t, [(scale * amp, f, ph) for amp, f, ph in unit])
    scale *= min(1.0, max_position / float(np.max(np.abs(p))))
    sines = [(scale * amp, f, ph) for amp, f, ph in unit]
    motion = multisine("", sines, duration, family="turbulence")
    rms = float(np.sqrt(np.mean(motion.acceleration[_grid(duration) >= FADE] ** 2)))
    return dataclasses.replace(motion, name=f"turbulence-s{seed}-{rms:.2g}",
                               summary=f"turbulence {low:g}-{high:g} Hz, {components} sines, {rms:.2g} rad/s² rms, "
                                       f"seed {seed}")


def _smooth_step(t: np.ndarray, start: float, rise: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A quintic step from 0 to 1 over [start, start + rise]: C², zero speed and acceleration at both ends."""
    x = np.clip((t - start) / rise, 0.0, 1.0)
    inside = (t > start) & (t < start + rise)
    s = x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x)
    ds = np.where(inside, 30.0 * x * x * (1.0 - x) ** 2 / rise, 0.0)
    dds = np.where(inside, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / rise ** 2, 0.0)
    return s, ds, dds


def washout(onsets: list[tuple[float, float]], *, rise: float = 0.4, omega: float = 1.5, zeta: float = 1.0,
            duration: float = 12.0, name: str = "washout") -> Motion:
    """Onsets and their washout: the commanded tilt u(t) is a sum of smooth steps (time, amplitude
    rad), and the axis follows what a second-order high-pass washout passes of it, y = u − z with
    z̈ = ω²(u − z) − 2ζω·ż (integrated on the grid with a fine semi-implicit step): the cabin
    tilts at each onset, then returns towards zero while the cue is held."""
    t = _grid(duration)
    u = np.zeros_like(t)
    du = np.zeros_like(t)
    ddu = np.zeros_like(t)
    for start, amplitude in onsets:
        s, ds, dds = _smooth_step(t, start, rise)
        u += amplitude * s
        du += amplitude * ds
        ddu += amplitude * dds
    z = np.zeros_like(t)
    dz = np.zeros_like(t)
    zk = vk = 0.0
    sub = 10
    h = GRID / sub
    for k in range(1, len(t)):
        for j in range(sub):  # u linear within the sample
            uu = u[k - 1] + (u[k] - u[k - 1]) * (j + 0.5) / sub
            vk += h * (omega * omega * (uu - zk) - 2.0 * zeta * omega * vk)
            zk += h * vk
        z[k], dz[k] = zk, vk
    ddz = omega * omega * (u - z) - 2.0 * zeta * omega * dz
    text = ", ".join(f"{1e3 * a:+.0f} mrad at {s:.3g} s" for s, a in onsets)
    return Motion(name, "washout", duration, u - z, du - dz, ddu - ddz,
                  f"onsets {text} through a {omega:.3g} rad/s washout")


def tiny(amplitude: float, hz: float, *, tilt: float = 0.05, tilt_hz: float = 0.1, duration: float = 14.0) -> Motion:
    """A small vibration of `amplitude` (near the play) on a slow tilt that reverses mid-run: the
    gear sits near a reversal while the small motion asks it to cross, or not."""
    return multisine(f"tiny-{1e3 * amplitude:.1f}mrad-{hz:.3g}Hz", [(tilt, tilt_hz, 0.0), (amplitude, hz, 0.0)],
                     duration, family="tiny",
                     summary=f"{1e3 * amplitude:.1f} mrad at {hz:.3g} Hz on a {1e3 * tilt:.0f} mrad, {tilt_hz:.3g} Hz tilt")


def library(play: float = 4.3633e-3, seed: int = 0) -> list[Motion]:
    """The bench's motion library. Seed 0 is the canonical library (the bench's and a tuning's);
    any other seed draws other motions of every family (tones, tilt frequencies, turbulence
    phases, onset times and sizes, tiny amplitudes): cases a tuning did not see. The canonical
    library spans what the draws span (the fast tones and fast tiny motions among them, and the
    tiny motions' corner, as large and as fast as any draw), so that a tuning is not judged on
    held-out motions faster than any it was tuned on."""
    if seed == 0:
        return [
            multisine("bench-cue", [(0.12, 0.35, 0.0), (0.03, 1.3, 0.7)],
                      summary="the default machine's front-axis cue: 120 mrad at 0.35 Hz + 30 mrad at 1.3 Hz"),
            multisine("two-tone", [(0.06, 0.5, 0.0), (0.012, 2.1, 1.0)]),
            multisine("tones-fast", [(0.03, 1.0, 0.0), (0.008, 3.6, 0.0)]),
            slow(0.05, 0.15),
            slow(0.1, 0.12),
            slow(0.2, 0.10),
            turbulence(1, 0.5),
            turbulence(2, 1.0),
            turbulence(3, 2.0),
            turbulence(10, 2.0),
            washout([(2.0, 0.10), (6.0, -0.08), (9.0, 0.05)]),
            washout([(2.0, -0.15), (7.0, 0.12)], rise=0.8, omega=1.0, name="washout-slow"),
            washout([(2.0, 0.08), (5.5, -0.1), (8.5, 0.06)], rise=0.3, omega=2.0, name="washout-fast"),
            tiny(2.0 * play, 1.0),
            tiny(0.5 * play, 3.0),
            tiny(1.5 * play, 3.6, tilt=0.03, tilt_hz=0.12),
            tiny(3.0 * play, 4.0),  # the draws' corner: the largest and the fastest at once
        ]
    rng = random.Random(seed)
    u = rng.uniform
    tone = [(u(0.04, 0.1), u(0.3, 0.7), u(0, 6.3)), (u(0.005, 0.03), u(1.0, 2.5), u(0, 6.3))]
    return [
        multisine(f"tones-s{seed}", tone),
        multisine(f"tones-fast-s{seed}", [(u(0.02, 0.05), u(0.7, 1.2), u(0, 6.3)), (u(0.003, 0.01), u(2.5, 4.0), 0.0)]),
        slow(round(u(0.05, 0.1), 3), u(0.08, 0.15)),
        slow(round(u(0.1, 0.2), 3), u(0.06, 0.12)),
        turbulence(100 * seed + 1, u(0.3, 0.8)),
        turbulence(100 * seed + 2, u(0.8, 1.5)),
        turbulence(100 * seed + 3, u(1.5, 2.5)),
        washout([(u(1.5, 2.5), u(-0.12, 0.12)), (u(5.0, 6.0), u(-0.12, 0.12)), (u(8.0, 9.0), u(-0.08, 0.08))],
                rise=u(0.3, 0.8), omega=u(1.0, 2.0), name=f"washout-s{seed}"),
        tiny(u(0.5, 3.0) * play, u(0.8, 4.0)),
        tiny(u(0.5, 3.0) * play, u(0.8, 4.0), tilt=u(0.02, 0.08), tilt_hz=u(0.08, 0.15)),
    ]
