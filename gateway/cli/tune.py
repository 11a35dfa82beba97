"""lashgate tune: a compensator's parameters searched over the bench's case library."""

from __future__ import annotations

import json
import sys
from contextlib import ExitStack
from pathlib import Path

import click

from gateway.cli.common import EXIT_OK, check_output_dir, config_option, fail_runtime, fail_usage, resolve_config, table


def _report_rows(summary: dict) -> list[list[str]]:
    rows = []
    for label in ("pid", "default", "tuned"):
        s = summary[label]
        rows.append([label] + [f"{s[f]['median']:.3g} / {s[f]['worst']:.3g}" for f in
                               ("rms_error_ratio", "rms_over_pid", "shock_over_pid", "torque_over_pid")])
    return rows


@click.command(short_help="Search a compensator's parameters over the bench's motion library.")
@config_option
@click.option("--axis", default=None, help="The axis whose mechanics the search runs on (default: the first).")
@click.option("--controller", "controller_name", default=None, metavar="NAME",
              help="The [controllers.NAME] to tune (default: the one the axis uses).")
@click.option("--budget", type=click.IntRange(1, 10000), default=24, show_default=True,
              help="Candidates to evaluate, the present parameters included (rounds of 8).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="The search's seed; the held-out cases are the library drawn with seed + 1.")
@click.option("--train-seed", "train_seeds", type=click.IntRange(min=0), multiple=True, default=(0,),
              show_default=True, metavar="N",
              help="The libraries the search is scored on (repeat it: --train-seed 0 --train-seed 2); seed 0 is "
                   "the canonical library. More libraries tune slower and overfit less. None may be seed + 1.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Processes to run on (default: every core). The result does not depend on it.")
@click.option("--output", "-o", "out_path", type=click.Path(dir_okay=False, writable=True, path_type=Path),
              default=None, callback=check_output_dir,
              help="Write the config fragment here (default: print it). Use it as a file of its own with "
                   "base = \"MACHINE.toml\" on top (TOML refuses a table the machine file already has, "
                   "so appending works only where it has none).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False, writable=True, path_type=Path),
              default=None, callback=check_output_dir,
              help="Write the full report (JSON: every case, every candidate) here.")
@click.option("--json", "as_json", is_flag=True, help="Print the full report as JSON instead of a table.")
def tune(config: str | None, axis: str | None, controller_name: str | None, budget: int, seed: int,
         train_seeds: tuple[int, ...], workers: int | None, out_path: Path | None, report_path: Path | None,
         as_json: bool) -> None:
    """Search a compensator's parameters (the torque-scheduled inverse's band, hysteresis,
    anticipation, crossing time, offset limits and fades; LinuxCNC's ramp; the fuzzy inverse's band) on
    the emulator in lock-step, over the bench's motion library and plant-mismatch grid, on every
    core. The cost favours the typical case and punishes every case worse than PID (tracking or
    seat shock) and torque beyond PID's + 2 %. The search is seeded and repeatable.

    Then it reports the tuned against the present parameters and PID on held-out cases (motions
    the search did not use), and writes a config fragment with the tuned values. The model, the
    loop gains and the play are not tuned: they come from the machine file (and `lashgate
    identify`).
    """
    from gateway.bench.scenario import ScenarioRefused
    from gateway.tuning.space import TuneError
    from gateway.tuning.tune import tune as run_tune

    cfg = resolve_config(config)
    axis = axis or next(iter(cfg.axes))
    label = "lashgate tune"
    bar = click.progressbar(length=1, label=label, file=sys.stderr, show_eta=True)
    shown = [0]
    drawn = ExitStack()  # the bar is drawn from the first step on, so a refusal is not printed after one

    def progress(done: int, total: int, text: str) -> None:
        if not shown[0]:
            drawn.enter_context(bar)
        if bar.length != total:
            bar.length = total
        bar.label = f"{label}: {text}"
        bar.update(done - shown[0])
        shown[0] = done

    try:
        with drawn:
            result = run_tune(cfg, axis, controller_name, budget=budget, seed=seed, workers=workers,
                              train_seeds=train_seeds, progress=progress, source=config or cfg.name)
    except (TuneError, ScenarioRefused) as exc:
        fail_usage(str(exc))
    if out_path is not None:
        try:
            out_path.write_text(result["fragment"])
        except OSError as exc:
            click.echo(result["fragment"], nl=False)  # the search's result is not lost with the file
            fail_runtime(f"cannot write {out_path}: {exc} (the fragment is printed above)")
        click.echo(f"fragment written to {out_path}", err=True)
    if report_path is not None:
        try:
            report_path.write_text(json.dumps(result, indent=1, allow_nan=False, default=float))
        except OSError as exc:
            fail_runtime(f"cannot write {report_path}: {exc}")
    if as_json:
        click.echo(json.dumps(result, indent=1, allow_nan=False, default=float))
        sys.exit(EXIT_OK)
    t = result["training"]
    click.echo(f"{result['controller']} on axis {axis}: training cost {t['cost_default']:.3f} -> "
               f"{t['cost_tuned']:.3f} over {len(t['cases'])} cases, {budget} candidates, seed {seed}")
    click.echo(table(["parameter", "present", "tuned"],
                     [[p["name"] + (f" ({p['unit']})" if p["unit"] else ""), f"{result['default'][p['name']]:.4g}",
                       f"{result['tuned'][p['name']]:.4g}"] for p in result["space"]]))
    held = result["held_out"]
    click.echo(f"\nheld-out cases ({len(held['cases'])}), median / worst:")
    click.echo(table(["", "rms / twin", "rms / PID", "seat shock / PID", "torque / PID"], _report_rows(held["summary"])))
    if out_path is None:
        click.echo("\n" + result["fragment"], nl=False)
    sys.exit(EXIT_OK)
