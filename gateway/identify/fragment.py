"""The identification's figures as a config fragment (TOML text) to merge into a machine config.

Only the play is written as a value: on the emulator the load-encoder play comes within 1 % of
the truth. The motor-side play, the stiffness and the inertias are written as comments with the
errors measured on the emulator (see README, Diagnostics): they are figures to look at, not
yet figures to control with.
"""

from __future__ import annotations


def fragment(axis: str, result: dict, source: str, when: str) -> str:
    load, motor, j = result.get("load_encoder"), result["motor_side"], result["inertia"]
    play = load["play"] if load else motor["play"]
    via = "the load encoder" if load else "the motor side only (experimental: off by up to 80 % on the emulator)"
    lines = [f"# lashgate identify: axis {axis}, {source}, {when}",
             f"# play from {via}; the other figures are estimates (see `lashgate identify --help`)",
             f"[axis.{axis}.plant.shaft]",
             f"backlash = {play:.4e}  # rad ({play * 180 / 3.141592653589793:.3f}°)"]
    if load:
        lines.append(f"# motor-side play {motor['play']:.4e} rad over {motor['crossings']} crossings (experimental)")
        ks = load.get("stiffness")
        lines.append(f"# stiffness ≈ {ks:.4g} N·m/rad (rough: +25..65 % on the emulator)" if ks else
                     "# stiffness: not identified (the sine did not load the gear enough)")
        lines.append(f"# inertia ≈ motor {j['motor_inertia']:.3g} + load {j['load_inertia']:.3g} kg·m² "
                     "(rough: motor +20..40 %, load +11 % on the emulator)")
    else:
        lines.append(f"# total inertia in contact ≈ {j['total_inertia']:.3g} kg·m² (rough)")
    return "\n".join(lines) + "\n"
