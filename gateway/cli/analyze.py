"""lashgate analyze: linear analysis of a configured loop."""

from __future__ import annotations

import json
import sys

import click

from gateway.cli.common import (
    EXIT_OK, Number, check_output_dir, config_option, fail_usage, resolve_config, table, write_picture,
)


@click.group(short_help="Linear analysis of the configured loops (limit cycles).")
def analyze() -> None:
    """Linear analysis of the configured loops."""


@analyze.command("limit-cycles", short_help="Describing-function prediction of backlash limit cycles.")
@config_option
@click.option("--controller", "controller_name", metavar="NAME", default=None,
              help="A [controllers.NAME] table of the config. Default: the axis' own controller.")
@click.option("--axis", "axis_name", metavar="NAME", default=None, help="The axis (default: the first).")
@click.option("--nonlinearity", type=click.Choice(["dead_zone", "play"]), default="dead_zone", show_default=True,
              help="dead_zone: the elastic shaft with a gap (input: the twist θd). play: friction-dominated "
                   "backlash in a position loop closed on the load (input: the motor position).")
@click.option("--verify", is_flag=True, help="Also run the emulator on the same loop and print the simulated cycle.")
@click.option("--duration", type=Number(min=0.5, max=600.0), default=6.0, show_default=True,
              help="--verify: simulated seconds (the cycle is measured over the last 1 s).")
@click.option("--json", "as_json", is_flag=True, help='Print {"intersections": [...]} as JSON.')
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, writable=True), callback=check_output_dir,
              help="Draw H(jω) and −1/N(A) to this PNG (needs the 'plot' extra: matplotlib).")
def limit_cycles(config: str | None, controller_name: str | None, axis_name: str | None, nonlinearity: str,
                 verify: bool, duration: float, as_json: bool, plot_path: str | None) -> None:
    """Predict limit cycles of an axis' loop by the describing function (docs/algorithms.md §5).

    For each predicted cycle: its frequency (omega rad/s, hz), amplitude (rad, of the
    nonlinearity's input: the shaft twist θd for the dead zone) and stability (a stable cycle is
    the one a running machine settles into). "none" where the loci do not meet.
    """
    from gateway.analysis.limit_cycles import dead_zone_cycles, play_cycles
    from gateway.analysis.loop import Loop, NotLinear

    cfg = resolve_config(config)
    axis_name = axis_name or next(iter(cfg.axes))
    if axis_name not in cfg.axes:
        fail_usage(f"no axis {axis_name!r} (axes: {', '.join(cfg.axes)})")
    ax = cfg.axes[axis_name]
    if controller_name is None:
        controller, controller_name = ax.controller, f"{axis_name}'s {ax.controller.type}"
    elif controller_name in cfg.controllers:
        controller = cfg.controllers[controller_name]
    else:
        fail_usage(f"no [controllers.{controller_name}] in the config (named controllers: "
                   f"{', '.join(cfg.controllers) or 'none'})")
    shaft = ax.plant.shaft
    if shaft.backlash <= 0.0:
        fail_usage(f"axis {axis_name!r} has no play (plant.shaft.backlash = 0): nothing to analyse")
    if plot_path:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            fail_usage("--plot needs matplotlib: pip install 'lashgate[plot]'")
    loop = Loop.of(ax, controller)
    omega_max = 0.9 * 3.141592653589793 * cfg.cycle_hz  # up to the loop's Nyquist frequency
    try:
        if nonlinearity == "dead_zone":
            found = dead_zone_cycles(loop, shaft.backlash / 2.0, shaft.stiffness, omega_max)
        else:
            found = play_cycles(loop, shaft.backlash, omega_max)
    except NotLinear as exc:
        fail_usage(str(exc))
    doc = {"config": cfg.name, "axis": axis_name, "controller": controller_name, "nonlinearity": nonlinearity,
           "half_gap": shaft.backlash / 2.0, "stiffness": shaft.stiffness,
           "intersections": [i.to_dict() for i in found]}
    if verify:
        from gateway.analysis.verify import simulated_cycle

        click.echo(f"verifying: {duration:g} s of the emulated loop...", err=True)
        doc["simulated"] = simulated_cycle(cfg, axis_name, controller, duration)
    if as_json:
        click.echo(json.dumps(doc, indent=2))
    else:
        click.echo(f"{cfg.name}, axis {axis_name}, {controller_name}, {nonlinearity} nonlinearity "
                   f"(half gap {shaft.backlash / 2:.4g} rad, ks {shaft.stiffness:g} N·m/rad)")
        if found:
            rows = [["predicted", f"{i.omega:.2f}", f"{i.hz:.2f}", f"{i.amplitude:.4g}",
                     "stable" if i.stable else "unstable"] for i in found]
        else:
            rows = [["predicted", "none", "", "", ""]]
        if verify:
            s = doc["simulated"]
            rows.append(["simulated", f"{s['omega']:.2f}" if s["cycle"] else "none",
                         f"{s['hz']:.2f}" if s["cycle"] else "", f"{s['amplitude']:.4g}", ""])
        click.echo(table(["", "omega rad/s", "hz", "amplitude rad", "stability"], rows))
    if plot_path:
        from gateway.analysis.plot import plot_loci

        write_picture(lambda path: plot_loci(loop, doc, omega_max, path), plot_path)
        click.echo(f"plot written to {plot_path}", err=True)
    sys.exit(EXIT_OK)
