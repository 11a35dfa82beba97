"""lashgate latency-test: the host's wake-up jitter at the configured cycle."""

from __future__ import annotations

import json
import sys

import click

from gateway.cli.common import EXIT_FAILURE, EXIT_OK, Number, config_option, resolve_config, seconds_bar


@click.command("latency-test", short_help="Measure the host's wake-up jitter at the machine's cycle.")
@config_option
@click.option("--duration", "-d", type=Number(min=0.1), default=10.0, show_default=True,
              help="Seconds to measure (minutes, with the machine's other load running, tell the truth).")
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
def latency_test(config: str | None, duration: float, as_json: bool) -> None:
    """Sleep until every cycle's deadline for DURATION, as the real-time loop does, and report how
    late the host woke: p50, p99, p99.9 and the worst, the late cycles, and whether the tightest
    watchdog of the configuration keeps a margin over the worst. Exits 1 if it does not. Run it
    with the machine's usual load (the simulator, a browser) for it to mean anything."""
    from gateway.runners.latency import latency_test as measure
    from gateway.runners.rt_setup import preempt_rt

    cfg = resolve_config(config)
    rt = preempt_rt()
    if not rt and not as_json:
        click.echo("lashgate latency-test: note: this kernel is not PREEMPT_RT; expect wake-ups of milliseconds "
                   "under load", err=True)
    with seconds_bar(duration, "measuring") as progress:
        result = measure(cfg, duration, progress=progress)
    p50, p99, p999 = result.lateness.percentiles(50, 99, 99.9)
    ok, words = result.verdict()
    doc = {"cycle_hz": cfg.cycle_hz, "cycles": result.cycles, "late_cycles": result.late_cycles,
           "lateness_p50_s": p50, "lateness_p99_s": p99, "lateness_p999_s": p999, "lateness_max_s": result.lateness.max,
           "tightest_watchdog": {"key": result.tightest[0], "s": result.tightest[1]}, "margin_ok": ok,
           "preempt_rt": rt}
    if as_json:
        click.echo(json.dumps(doc, indent=2))
    else:
        click.echo(f"{result.cycles} cycles at {cfg.cycle_hz:g} Hz: wake-up lateness p50 {p50 * 1e6:.0f} µs, "
                   f"p99 {p99 * 1e6:.0f} µs, p99.9 {p999 * 1e6:.0f} µs, max {result.lateness.max * 1e6:.0f} µs; "
                   f"{result.late_cycles} cycles later than 20 % of the period")
        click.echo(words)
    sys.exit(EXIT_OK if ok else EXIT_FAILURE)
