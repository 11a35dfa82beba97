"""lashgate plot: a recorded session as a picture."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from gateway.cli.common import (
    EXIT_OK, check_output_dir, config_option, fail_runtime, fail_usage, recording, resolve_config, table, write_picture,
)


@click.command(short_help="Plot a recorded session: positions, motor − load, torques, gap crossings.")
@click.argument("file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@config_option
@click.option("--output", "-o", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=check_output_dir,
              help="PNG to write (default: FILE with .png, refused if it exists: name it with -o to replace it).")
@click.option("--json", "as_json", is_flag=True, help="Print the per-axis summary as JSON.")
def plot(file: Path, config: str | None, output: Path | None, as_json: bool) -> None:
    """Read FILE (any format python-can reads: .log, .asc, .blf, .csv, ...), decode it with the
    DBC and the config's scalings, and draw per axis the motor and load positions, motor − load
    (the play and the twist), and the commanded torque, with each gap crossing (a sign change of
    the torque) marked and EMCYs dashed. Needs matplotlib (pip install 'lashgate[plot]')."""

    from gateway.monitoring.session_trace import SessionTrace

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        fail_usage("plot needs matplotlib: pip install 'lashgate[plot]'")
    cfg = resolve_config(config)
    out = output or file.with_suffix(".png")
    if output is None and out.exists():
        fail_usage(f"{out} exists: name the picture with -o (the same name replaces it)")
    trace = SessionTrace(cfg)
    for frame in recording(file):
        trace.add(frame)
    summary = trace.summary()
    if not any(a["feedback"] or a["commands"] for a in summary["axes"].values()):
        fail_runtime(f"{file}: no frame of the configured axes ({trace.frames} frames read; is it the right --config?)")
    from gateway.monitoring.session_plot import plot_session

    write_picture(lambda path: plot_session(trace, path, f"{file.name}: {cfg.name}, {summary['duration_s']:.1f} s"), out)
    summary["plot"] = str(out)
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    else:
        rows = [[n, str(a["feedback"]), str(a["commands"]), str(a["gap_crossings"]),
                 "-" if a["torque_rms"] is None else f"{a['torque_rms']:.1f}",
                 "-" if a["motor_minus_load_span"] is None else f"{a['motor_minus_load_span'] * 1e3:.2f}"]
                for n, a in summary["axes"].items()]
        click.echo(table(["axis", "feedback", "commands", "gap crossings", "torque rms N·m", "motor−load span mrad"], rows))
        click.echo(f"{summary['frames']} frames over {summary['duration_s']:.2f} s; plot written to {out}")
    sys.exit(EXIT_OK)
