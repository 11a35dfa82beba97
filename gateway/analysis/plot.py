"""The describing-function picture: H(jω) against −1/N(A), with the predicted cycles marked."""

from __future__ import annotations

import numpy as np

from gateway.analysis.limit_cycles import OMEGA_MIN, dead_zone_gain, play_loop_response
from gateway.analysis.loop import Loop


def plot_loci(loop: Loop, doc: dict, omega_max: float, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.geomspace(OMEGA_MIN, omega_max, 4000)
    fig, ax = plt.subplots(figsize=(8, 6))
    alpha, k = doc["half_gap"], doc["stiffness"]
    if doc["nonlinearity"] == "dead_zone":
        h = loop.response(w)
        amps = np.geomspace(alpha * 1.0001, alpha * 1e3, 500)
        locus = np.array([-1.0 / dead_zone_gain(a, alpha, k) for a in amps], dtype=complex)
        label = "H(jω), twist per shaft torque"
    else:
        import control

        h = play_loop_response(loop, w)
        nl = control.friction_backlash_nonlinearity(2 * alpha)
        amps = np.geomspace(alpha * 1.001, alpha * 1e3, 500)
        locus = np.array([-1.0 / nl.describing_function(a) for a in amps])
        label = "L(jω), motor per load position"
    ax.plot(h.real, h.imag, label=label)
    ax.plot(locus.real, locus.imag, "--", label="−1/N(A)")
    linear = loop.response if doc["nonlinearity"] == "dead_zone" else (lambda w: play_loop_response(loop, w))
    for i in doc["intersections"]:
        hw = linear(np.array([i["omega"]]))[0]
        ax.plot(hw.real, hw.imag, "o", color="red")
        ax.annotate(f"{i['hz']:.1f} Hz, A {i['amplitude']:.3g} rad, {'stable' if i['stable'] else 'unstable'}",
                    (hw.real, hw.imag), fontsize=8)
    span = max(abs(locus.real).min() * 20, 1e-9)
    ax.set_xlim(-span, span / 4)
    ax.set_ylim(-span / 2, span / 2)
    ax.axhline(0, color="grey", lw=0.5)
    ax.axvline(0, color="grey", lw=0.5)
    ax.set_xlabel("real")
    ax.set_ylabel("imaginary")
    ax.set_title(f"{doc['config']} {doc['axis']}: {doc['controller']} ({doc['nonlinearity']})")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
