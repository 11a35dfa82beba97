"""lashgate config: check a configuration and say what it describes."""

from __future__ import annotations

import json
import math
import sys

import click

from gateway.cli.common import EXIT_OK, EXIT_USAGE, resolve_config, table
from gateway.fieldbus.bus_load import bus_load, over_budget
from gateway.config.tables import controller_table, shared_controller


@click.group(short_help="Check machine configurations.")
def config() -> None:
    """Machine configurations."""


@config.command("schema", short_help="Print the configuration reference (every key, unit, default, bounds).")
@click.argument("section", required=False)
@click.option("--json", "as_json", is_flag=True, help="Print the reference as JSON.")
def schema(section: str | None, as_json: bool) -> None:
    """Print every key a machine configuration takes, with its unit, default, bounds and meaning,
    read from the schema the loader validates against. SECTION narrows it to the sections whose
    name contains it (e.g. 'drive', 'watchdog', 'torque_inverse').
    """
    from dataclasses import asdict

    from gateway.config.reference import reference

    # "axis.plant" finds [axis.NAME.plant]: the name's placeholder may be left out
    keys = [k for k in reference()
            if section is None or section in k.section or section in k.section.replace("NAME.", "")]
    if not keys:
        click.echo(f"lashgate: no section matches {section!r} (`lashgate config schema` lists them all)", err=True)
        sys.exit(EXIT_USAGE)
    if as_json:
        click.echo(json.dumps([asdict(k) for k in keys], indent=2))
        return
    current = None
    for k in keys:
        if k.section != current:
            current = k.section
            click.echo(f"\n{current or '(top level)'}")
        default = k.default if k.default == "required" else k.default and f"default {k.default}"
        detail = ", ".join(x for x in (k.kind, k.unit and k.unit != "1" and f"unit {k.unit}", default, k.bounds) if x)
        click.echo(f"  {k.name}: {k.doc} [{detail}]")


@config.command("show", short_help="Print a preset's file, to start a machine file from.")
@click.argument("preset", metavar="PRESET")
def show(preset: str) -> None:
    """Print PRESET's TOML (e.g. `lashgate config show motion-base-3dof > my-machine.toml`).
    A file that begins with `base = "PRESET"` needs only the keys it changes."""
    from gateway.resources import preset_names, preset_path

    path = preset_path(preset)
    if not path.is_file():
        click.echo(f"lashgate: no preset {preset!r} (presets: {', '.join(preset_names())})", err=True)
        sys.exit(EXIT_USAGE)
    click.echo(path.read_text(encoding="utf-8"), nl=False)
    sys.exit(EXIT_OK)


@config.command("check", short_help="Validate a configuration and print what it describes.")
@click.argument("file", metavar="FILE|PRESET", required=False)
@click.option("--config", "-c", "config_file", metavar="FILE|PRESET", default=None,
              help="The configuration (the same as the argument; every other command takes it so).")
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
def check(file: str | None, config_file: str | None, as_json: bool) -> None:
    """Validate FILE and print what it describes: axes, play, resonances and the bus load.

    Exits 2 with the file, key and expectation on an invalid config, 1 if the worst-case bus
    load exceeds the configured bus.load_limit.
    """
    if file and config_file and file != config_file:
        click.echo("lashgate: config check: give the configuration once (FILE or --config)", err=True)
        sys.exit(EXIT_USAGE)
    file = file or config_file
    if not file:
        click.echo("lashgate: config check: name a FILE or PRESET (or --config)", err=True)
        sys.exit(EXIT_USAGE)
    cfg = resolve_config(file)
    load = bus_load(cfg)
    axes = {}
    for name, ax in cfg.axes.items():
        p = ax.plant
        jeq = p.motor_inertia * p.load_inertia / (p.motor_inertia + p.load_inertia)
        axes[name] = {
            "node": ax.node,
            "shaft_model": p.shaft.model,
            "play_rad": p.shaft.backlash,
            "play_deg": math.degrees(p.shaft.backlash),
            "locked_resonance_hz": math.sqrt(p.shaft.stiffness / jeq) / (2 * math.pi),
            "controller": ax.controller.type,
            "controller_table": controller_table(cfg, name),
            "shared_controller": shared_controller(cfg, name),
            "compensator_play_rad": getattr(ax.controller, "play", None),
            "load_encoder": ax.encoder.has_load_encoder,
            "max_torque": ax.limits.max_torque,
        }
    report = {
        "file": file, "machine": cfg.name, "cycle_hz": cfg.cycle_hz, "axes": axes,
        "bus_load_worst": load.worst, "bus_load_typical": load.typical, "bus_load_limit": cfg.bus.load_limit,
        "max_cycle_hz_within_limit": load.max_rate(cfg.bus.load_limit),
    }
    problem = over_budget(cfg, load)
    if as_json:
        click.echo(json.dumps(report, indent=2))
    else:
        verdict = "ok" if problem is None else "valid, but over its bus budget (below)"
        click.echo(f"{file}: {verdict}: {cfg.name}: {cfg.description}")
        rows = [[n, str(a["node"]), a["shaft_model"], f"{a['play_deg']:.3f}°", f"{a['locked_resonance_hz']:.1f} Hz",
                 a["shared_controller"] or f"own {a['controller']}", "" if a["compensator_play_rad"] is None
                 else f"{math.degrees(a['compensator_play_rad']):.3f}°", "yes" if a["load_encoder"] else "no",
                 f"{a['max_torque']:g}"] for n, a in axes.items()]
        click.echo(table(["axis", "node", "shaft", "plant play", "resonance", "controller", "its play", "load encoder",
                          "max torque N·m"], rows))
        click.echo(f"bus at {cfg.cycle_hz:g} Hz: worst case {load.worst * 100:.1f} %, typical "
                   f"{load.typical * 100:.1f} % of {cfg.bus.bitrate / 1e6:g} Mbit/s (limit {cfg.bus.load_limit * 100:.0f} %, "
                   f"fits up to {load.max_rate(cfg.bus.load_limit):.0f} Hz)")
    if problem is not None:
        click.echo(f"{file}: {problem}", err=True)
    sys.exit(EXIT_OK if problem is None else EXIT_USAGE)  # over the bus budget is a configuration error, as in run
