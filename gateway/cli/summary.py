"""The result summary of a gateway job (gateway.runners.lifecycle.summary) as a table."""

from __future__ import annotations

import click

from gateway.cli.common import table


def error_text(axis, value: float) -> str:
    return f"{value:.3f} rad/s" if axis.speed_loop else f"{value * 1e3:.3f} mrad"


def print_summary(summary: dict, gw) -> None:
    if summary.get("interrupted"):
        click.echo("stopped by a signal (SIGINT or SIGTERM) before the end; the drives were left disabled")
    rows = []
    for name, a in summary["axes"].items():
        ax = gw.axes[name]
        rows.append([name, str(a["node"]), a["state"], error_text(ax, a["rms_error"]),
                     error_text(ax, a["peak_error"]), f"{a['peak_torque']:.1f}", str(a["commands_sent"]),
                     str(a["feedback_received"]), str(a["missed_cycles"])])
    click.echo(table(["axis", "node", "final state", "rms error", "peak error", "peak torque N·m",
                      "frames sent", "frames received", "missed cycles"], rows))
    b = summary["bus"]
    click.echo(f"\n{summary['cycles']} cycles at {summary['cycle_hz']:g} Hz, {summary['late_cycles']} late "
               f"(lateness p50 {summary['lateness_p50_s'] * 1e6:.0f} µs, p99 {summary['lateness_p99_s'] * 1e6:.0f} µs, "
               f"max {summary['lateness_max_s'] * 1e6:.0f} µs); bus {b['interface']}:{b['channel']} "
               f"{b['frames_sent']} frames sent, {b['frames_received']} received, {b['send_errors']} send errors, "
               f"worst-case load {b['load_worst'] * 100:.0f} %")
    if summary["paced"]:
        click.echo("the built-in emulator ran in lock-step, paced by the wall clock: the host's stalls slowed the "
                   f"run ({summary['late_cycles']} late cycles) instead of reaching the watchdogs")
    else:
        click.echo(f"frame in to command out: p50 {summary['latency_p50_s'] * 1e6:.0f} µs, "
                   f"p99 {summary['latency_p99_s'] * 1e6:.0f} µs, max {summary['latency_max_s'] * 1e6:.0f} µs")
    rt = {k: v for k, v in summary.get("realtime", {}).items() if k != "kernel"}
    if rt:
        click.echo("real-time set-up: " + "; ".join(f"{k}: {v}" for k, v in rt.items())
                   + f"; kernel {summary['realtime'].get('kernel', '?')}")
    if b["send_errors"]:
        click.echo(f"send errors: {b['send_errors']} (last: {b['last_send_error']}); the frames were dropped, "
                   "the drives' command watchdogs cover a lasting loss")
    if b["receive_errors"]:
        click.echo(f"receive errors: {b['receive_errors']} (last: {b['last_receive_error']})")
    if b["error_frames"]:
        click.echo(f"bus error frames: {b['error_frames']}, bus-off {b['bus_off']} times (last: {b['last_bus_error']}); "
                   "recovery is the interface's: ip link set DEV type can restart-ms 100")
    faults = {name: a["fault"] for name, a in summary["axes"].items() if a["fault"]}
    for name, reason in faults.items():
        click.echo(f"axis {name}: FAULT: {reason}")
    if any(r.startswith("drive reports Fault") for r in faults.values()):
        click.echo("(a fault latched in a drive is cleared only on request: run again with --reset-faults)")

