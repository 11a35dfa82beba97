"""lashgate busload: the bus budget of a configuration."""

from __future__ import annotations

import json
import sys

import click

from gateway.cli.common import EXIT_OK, EXIT_USAGE, config_option, resolve_config, table
from gateway.fieldbus.bus_load import bus_load, cycle_frames, message_lengths, over_budget
from gateway.protocol.frames import frame_bits


@click.command(short_help="Per-cycle and total bus load of a configuration, and the rate that fits.")
@config_option
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
def busload(config: str | None, as_json: bool) -> None:
    """The frames every cycle puts on the bus (SYNC, per axis COMMAND, FEEDBACK, LOAD_FEEDBACK),
    their bits with worst-case and typical bit stuffing (linux/can/length.h), the background of
    heartbeats (and CAN setpoints), the total load at cycle_hz, and the largest cycle rate within
    bus.load_limit. Exits 1 when the configuration is over its limit."""
    cfg = resolve_config(config)
    load = bus_load(cfg)
    lengths = message_lengths(cfg)
    rows = [(f"{kind}_{node} ({name})" if node else kind, lengths[kind]) for kind, node, name in cycle_frames(cfg)]
    limit = cfg.bus.load_limit
    doc = {
        "machine": cfg.name, "cycle_hz": cfg.cycle_hz, "bitrate": cfg.bus.bitrate, "load_limit": limit,
        "per_cycle": [{"frame": f, "dlc": d, "bits_worst": frame_bits(d, True), "bits_typical": frame_bits(d, False)}
                      for f, d in rows],
        "bits_per_cycle_worst": load.bits_per_cycle_worst, "bits_per_cycle_typical": load.bits_per_cycle_typical,
        "background_bits_per_s": load.heartbeat_bits_per_s,
        "load_worst": load.worst, "load_typical": load.typical,
        "cycle_time_worst_s": load.bits_per_cycle_worst / cfg.bus.bitrate,
        "max_cycle_hz_within_limit": load.max_rate(limit),
        "fits": over_budget(cfg, load) is None,
    }
    if as_json:
        click.echo(json.dumps(doc, indent=2))
    else:
        click.echo(table(["frame each cycle", "DLC", "bits worst", "bits typical"],
                         [[r["frame"], str(r["dlc"]), str(r["bits_worst"]), str(r["bits_typical"])]
                          for r in doc["per_cycle"]]))
        click.echo(f"\n{load.bits_per_cycle_worst} bits a cycle worst case ({doc['cycle_time_worst_s'] * 1e6:.0f} µs of "
                   f"the {1e6 / cfg.cycle_hz:.0f} µs cycle at {cfg.bus.bitrate / 1e6:g} Mbit/s), "
                   f"{load.bits_per_cycle_typical} typical; heartbeats and setpoints {load.heartbeat_bits_per_s:.0f} bit/s")
        click.echo(f"at {cfg.cycle_hz:g} Hz: {load.worst * 100:.1f} % worst case, {load.typical * 100:.1f} % typical "
                   f"(limit {limit * 100:.0f} %); fits up to {load.max_rate(limit):.0f} Hz"
                   + ("" if doc["fits"] else f": OVER the limit, lower cycle_hz to {load.max_rate(limit):.0f} Hz"))
    sys.exit(EXIT_OK if doc["fits"] else EXIT_USAGE)  # a configuration error, as in run
