"""lashgate replay: re-run a recorded session offline through the gateway core."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from gateway.cli.common import EXIT_OK, config_option, fail_runtime, fail_usage, recording, resolve_config, table


@click.command(short_help="Feed a recorded session into the gateway core offline, with another controller.")
@click.argument("file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@config_option
@click.option("--controller", "controller_name", metavar="NAME", default=None,
              help="Replay with this [controllers.NAME] on every axis (default: the config's).")
@click.option("--json", "as_json", is_flag=True, help="Print the comparison as JSON.")
def replay(file: Path, config: str | None, controller_name: str | None, as_json: bool) -> None:
    """Read FILE (any format python-can reads), feed its drive frames into a fresh gateway core at
    their recorded times (each recorded SYNC ticks it), and compare the torques the core commands
    with those recorded, per axis. Open loop: the feedback is the recording's."""

    from gateway.bench.variants import with_controller
    from gateway.runners.replay import replay as run_replay

    cfg = resolve_config(config)
    if controller_name is not None:
        if controller_name not in cfg.controllers:
            fail_usage(f"no [controllers.{controller_name}] (named controllers: {', '.join(cfg.controllers) or 'none'})")
        cfg = with_controller(cfg, controller_name)
    frames = recording(file)  # in the order they were logged: the order they were handled
    if not frames:
        fail_runtime(f"{file} holds no frames")
    done = run_replay(cfg, frames)
    result = {n: r.difference() for n, r in done.axes.items()}
    if as_json:
        click.echo(json.dumps({"file": str(file), "controller": controller_name or "config",
                               "references": done.references, "machine_states": done.machine_states,
                               "skipped_before_sync_s": done.skipped_before_sync, "axes": result}, indent=2))
    else:
        click.echo(f"references: {done.references}"
                   + ("" if done.references == "recorded" else
                      " (the recording holds none: not lashgate's own log; a parked or service session did not "
                      "follow the cue)")
                   + (f"; machine states {' → '.join(done.machine_states)}" if done.machine_states else "")
                   + (f"; time from the first SYNC, {done.skipped_before_sync:.2f} s after the recording began"
                      if done.skipped_before_sync > 0 else ""))
        rows = [[n, str(d["cycles"]), "-" if d["rms_difference"] is None else f"{d['rms_difference']:.2f}",
                 "-" if d["peak_difference"] is None else f"{d['peak_difference']:.1f}",
                 "-" if d["cycles"] == 0 else f"{d['recorded_torque_rms']:.1f}"] for n, d in result.items()]
        click.echo(table(["axis", "cycles", "rms torque difference N·m", "peak N·m", "recorded torque rms N·m"], rows))
    sys.exit(EXIT_OK)
