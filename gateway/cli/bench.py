"""lashgate bench: lock-step scenarios, scored on the backlash plant and a zero-play twin."""

from __future__ import annotations

import sys

import click

from gateway.cli.common import (
    EXIT_OK, EXIT_USAGE, check_output_dir, config_option, fail_runtime, fail_usage, resolve_config, table, write_picture,
)


def _complete_scenario(ctx, param, incomplete: str):
    from gateway.bench.scenario import SCENARIOS
    import gateway.bench.scenarios  # noqa: F401

    return [n for n in SCENARIOS if n.startswith(incomplete)]


@click.command(short_help="Lock-step scenarios from the papers, scored against a zero-play twin.")
@click.argument("scenario_name", metavar="SCENARIO", required=False, shell_complete=_complete_scenario)
@config_option
@click.option("--list", "list_only", is_flag=True, help="List the scenarios and exit.")
@click.option("--json", "as_json", is_flag=True, help="Print the full result as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, writable=True), callback=check_output_dir,
              help="Draw the scenario's figures to this PNG (needs the 'plot' extra: matplotlib).")
@click.option("--profile", type=click.Choice(["native", "cia402", "odrive"]), default=None,
              help="Run every machine of the scenario on this drive profile (default: each preset's own; "
                   "odrive has no load encoder, so the scenarios whose compensators learn from it are refused).")
@click.option("--seed", type=click.IntRange(min=0), default=None,
              help="Draw the motions with this seed: 0 is the canonical library, any other draws motions of "
                   "every family that no tuning saw (`library` and `spring-balance`; default 0).")
def bench(scenario_name: str | None, config: str | None, list_only: bool, as_json: bool, plot_path: str | None,
          profile: str | None, seed: int | None) -> None:
    """Run SCENARIO in lock-step simulated time (deterministic: the same run gives the same JSON).

    Every run is scored on the backlash plant and on a zero-play twin with the same controller
    and input. Metrics are SI: rms_error, peak_error, rms_error_ratio (to the twin), osc_p2p and
    osc_hz (of the error, final 1 s), time_in_gap (s), closing_speed_max (rad/s), shock_peak (rad/s², load
    acceleration beyond the twin's), torque_rms (N·m).

    The paper scenarios run the paper's machines; `library` and `spring-balance` run on --config's
    machine (its first axis) when one is given, and on the motions --seed draws (`lashgate tune
    --seed N` holds out seed N + 1).
    """
    from gateway.bench.scenario import SCENARIOS, to_json
    import gateway.bench.scenarios  # noqa: F401  (registers the scenarios)

    if list_only or not scenario_name:
        if not list_only:
            click.echo("lashgate bench: name a SCENARIO (or --list)\n", err=True)
        click.echo(table(["scenario", "what it reproduces"], [[s.name, s.summary] for s in SCENARIOS.values()]))
        sys.exit(EXIT_OK if list_only else EXIT_USAGE)
    sc = SCENARIOS.get(scenario_name)
    if sc is None:
        click.echo(f"lashgate: unknown scenario {scenario_name!r}; known: {', '.join(SCENARIOS)}", err=True)
        sys.exit(EXIT_USAGE)
    if plot_path:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            click.echo("lashgate: --plot needs matplotlib: pip install 'lashgate[plot]'", err=True)
            sys.exit(EXIT_USAGE)
    from gateway.bench.scenario import ScenarioRefused
    from gateway.bench.variants import bench_machine, bench_profile, bench_seed

    def only_where(given: bool, option: str, attr: str, instead: str) -> None:
        """Refuse an option the scenario does not take, naming those that do."""
        if given and not getattr(sc, attr):
            fail_usage(f"scenario {sc.name} {instead}; {option} is for "
                       + ", ".join(s.name for s in SCENARIOS.values() if getattr(s, attr)))

    only_where(config is not None, "--config", "takes_machine", "runs its own machine (the paper's)")
    only_where(seed is not None, "--seed", "draws_motions", "runs fixed motions")
    machine = resolve_config(config) if config is not None else None
    with bench_profile(profile), bench_machine(machine), bench_seed(seed or 0):
        try:
            result = sc.run(lambda text: click.echo(f"{sc.name}: {text}", err=True))
        except ScenarioRefused as exc:
            fail_usage(str(exc))
    if profile:
        result["profile"] = profile
    if as_json:
        click.echo(to_json(result))
    elif sc.text is not None:
        click.echo(sc.text(result))
    else:
        rows = []
        for r in result["runs"]:
            m = r["metrics"]
            variant = ", ".join(f"{k}={v}" for k, v in r.items() if k not in ("controller", "plant", "metrics"))
            rows.append([r["controller"], r["plant"], variant, f"{m['rms_error']:.4g}",
                         f"{m.get('rms_error_ratio', 1.0):.3g}", f"{m['osc_p2p']:.3g}", f"{m['time_in_gap']:.3f}",
                         f"{m['closing_speed_max']:.3g}", f"{m.get('shock_peak', 0.0):.3g}", f"{m['torque_rms']:.4g}"])
        click.echo(table(["controller", "plant", "variant", "rms_error", "ratio", "osc_p2p", "time_in_gap s",
                          "closing rad/s", "shock rad/s²", "torque_rms N·m"], rows))
        extra = {k: v for k, v in result.items() if k not in ("scenario", "description", "runs") and not k.startswith("_")}
        for k, v in extra.items():
            click.echo(f"{k}: {v}")
    if plot_path:
        if sc.plot is None:
            fail_runtime(f"scenario {sc.name} has no plot")
        write_picture(lambda path: sc.plot(result, path), plot_path)
        click.echo(f"plot written to {plot_path}", err=True)
    sys.exit(EXIT_OK)
