"""lashgate identify: the guarded identification routine on one axis."""

from __future__ import annotations

import dataclasses
import json
import sys
import threading
import time
from pathlib import Path

import click

from gateway.cli.common import (
    EXIT_OK, Number, check_output_dir, config_option, fail_core, fail_runtime, fail_usage, resolve_config, seconds_bar,
    stop_on_signals,
)


@click.command(short_help="Measure an axis' play, inertias and stiffness with guarded slow strokes.")
@config_option
@click.option("--axis", "axis_name", required=True, metavar="NAME", help="The axis to identify.")
@click.option("--max-torque", type=Number(min=0.0, min_open=True), default=None,
              help="Torque limit during the routine, N·m (default: a quarter of the axis' max_torque).")
@click.option("--amplitude", type=Number(min=0.0, min_open=True, max=0.1), default=0.006, show_default=True,
              help="Stroke each side of where the axis stands, rad (more than the play: each stroke must "
                   "cross the gap and push the load some way).")
@click.option("--speed", type=Number(min=0.0005, max=0.2), default=0.0025, show_default=True,
              help="Stroke speed, rad/s (slow: the motor-side play is the travel to where the torque rises, "
                   "which lags by some ms).")
@click.option("--reversals", type=click.IntRange(min=2, max=100), default=6, show_default=True)
@click.option("--output", "-o", type=click.Path(dir_okay=False, path_type=Path), default=None,
              callback=check_output_dir, help="Write the config fragment here (default: print it).")
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
def identify(config: str | None, axis_name: str, max_torque: float | None, amplitude: float, speed: float,
             reversals: int, output: Path | None, as_json: bool) -> None:
    """Run a guarded identification on one axis and write what it measured as a config fragment.

    The axis runs slow strokes of ±AMPLITUDE about where it stands under the plain PID (no
    compensator), at most MAX-TORQUE, then a small 4 Hz sine; every watchdog stays armed, any
    fault aborts at zero torque, and the axis is disabled at the end. From the recording:

    \b
    - the play from the motor side: each stroke leaves a flank from rest and crosses the gap at
      constant speed; the motor's travel to where the loop's torque steps up (it meets the
      other flank and pushes the load) is the play;
    - with a load encoder: the play from motor − load pushing up against pushing down, both
      inertias from the sine's torque balance and the stiffness from its flanks;
    - on the emulator, over 33 plants unlike the model (benchmarks/identify_grid.py), the
      plays within 1.7 % (motor side) and 0.6 % (load encoder), the stiffness within 10.5 %,
      the inertias within 0.7 % (motor) and 4.4 % (load), the load's friction within 10.3 %.

    The fragment is the axis' own (each gearbox has its own play): [axis.NAME.controller] is the
    controller the axis ran (base = "NAME") with the measured play and, with a load encoder, the
    measured inertias and stiffness as its model, and the load's Coulomb friction (the torque's
    step on meeting the flank; the other frictions stay as configured); [axis.NAME.model],
    what the encoder cross-check believes, takes them too. The other axes keep theirs.

    The load must stay where it is while the motor crosses the gap: identify where its weight
    is balanced (its friction holds it), not where it rests on one flank.

    With the config's bus on `virtual` it runs against the built-in emulator in simulated time;
    otherwise on the bus in real time, against the drives. Ctrl-C stops at zero torque.
    """
    from gateway.identify.estimate import IdentificationError
    from gateway.identify.excitation import ExcitationSettings
    from gateway.identify.fragment import fragment
    from gateway.identify.routine import Identification, IdentifyRefused, IdentifySettings
    from gateway.identify.session import run_identification
    from gateway.runners.bus import BusOpenError
    from gateway.runners.realtime import CoreFailure

    cfg = resolve_config(config)
    try:
        settings = IdentifySettings(dataclasses.replace(ExcitationSettings(), amplitude=amplitude, speed=speed,
                                                        reversals=reversals), max_torque=max_torque)
    except ValueError as exc:
        fail_usage(str(exc))
    try:
        idn = Identification(cfg, axis_name, settings)
    except IdentifyRefused as exc:
        fail_usage(str(exc))
    emulated = cfg.bus.interface == "virtual"
    duration = settings.excitation.duration + 2.0
    click.echo(f"lashgate identify: axis {axis_name}, ±{amplitude:g} rad at {speed:g} rad/s, {reversals} reversals, "
               f"then a 4 Hz sine; torque limit {idn.axis.cfg.limits.max_torque:g} N·m; "
               f"{'the built-in emulator, simulated time' if emulated else f'{cfg.bus.interface}:{cfg.bus.channel}, real time'}"
               f" (about {duration:.0f} s)", err=True)
    stop = threading.Event()
    with seconds_bar(duration, "identifying") as progress:
        with stop_on_signals(stop):
            try:
                run_identification(idn, duration, stop, progress)
            except BusOpenError as exc:
                fail_runtime(str(exc))
            except CoreFailure as exc:
                fail_core(exc)
    limit = idn.axis.cfg.limits.max_torque
    at_limit = (f" (the torque stood at the {limit:g} N·m limit: is --max-torque too small for the axis' weight?)"
                if any(abs(r[4]) >= 0.99 * limit for r in idn.rows) else "")
    if idn.aborted:
        fail_runtime(f"identification aborted: {idn.aborted}{at_limit}; the axis is at zero torque")
    try:
        result = idn.result()
    except IdentificationError as exc:
        fail_runtime(f"identification failed: {exc}{at_limit}")
    text = fragment(axis_name, result, "emulated" if emulated else f"{cfg.bus.interface}:{cfg.bus.channel}",
                    time.strftime("%Y-%m-%d %H:%M"), cfg)
    if output is not None:
        output.write_text(text)
        click.echo(f"lashgate identify: fragment written to {output}", err=True)
    if as_json:
        click.echo(json.dumps({"axis": axis_name, "emulated": emulated, **result}, indent=2))
    elif output is None:
        click.echo(text, nl=False)
    sys.exit(EXIT_OK)
