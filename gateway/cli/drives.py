"""lashgate drives: find, inspect, check and configure the machine's CiA 402 drives."""

from __future__ import annotations

import dataclasses
import json
import sys

import click

from gateway.cli.common import EXIT_FAILURE, EXIT_OK, Number, config_option, fail_runtime, fail_usage, resolve_config


def _options(f):
    f = click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")(f)
    f = click.option("--timeout", type=Number(min=0.01, max=30.0), default=1.0, show_default=True,
                     help="Seconds to wait for each SDO answer.")(f)
    f = click.option("--emulator/--no-emulator", default=None,
                     help="Answer with the built-in emulated drives. Default: on for the virtual bus, off otherwise.")(f)
    f = click.option("--axis", "axes", metavar="NAME", multiple=True, help="Only this axis (repeatable).")(f)
    return config_option(f)


@click.group(short_help="Find, inspect, check and configure CiA 402 drives over SDO.")
def drives() -> None:
    """The CiA 402 drives of the machine, off the cyclic path (SDO and NMT, with the canopen
    package). On the virtual bus the built-in emulated drives answer."""


def _run(job: str, config, axes, emulator, timeout, as_json) -> None:
    import logging

    from gateway.commissioning.checks import CommissioningError
    from gateway.runners.commissioning import commissioning

    logging.getLogger("canopen").setLevel(logging.ERROR)  # its warnings repeat what the error below says
    cfg = resolve_config(config)
    if any(ax.drive.profile != "cia402" for ax in cfg.axes.values()):
        fail_usage(f"{cfg.name}: its drives are not on the cia402 profile (drive.profile); nothing to commission")
    unknown = [a for a in axes if a not in cfg.axes]
    if unknown:
        fail_usage(f"no axis {unknown[0]!r} (axes: {', '.join(cfg.axes)})")
    names = list(axes) or list(cfg.axes)
    with_emulator = cfg.bus.interface == "virtual" if emulator is None else emulator
    try:
        with commissioning(cfg, with_emulator, timeout) as c:
            if job == "scan":
                found = c.scan()
                doc = {"nodes": {str(n): a for n, a in found.items()},
                       "missing": {a: cfg.axes[a].node for a in names if cfg.axes[a].node not in found}}
            else:
                reports = [getattr(c, job)(name) for name in names]
                doc = {"drives": [dataclasses.asdict(r) for r in reports]}
    except CommissioningError as exc:
        if "cannot be read" in str(exc) or "no EDS file" in str(exc):
            fail_usage(str(exc))
        fail_runtime(str(exc))
    _print(job, doc, as_json)
    bad = doc.get("missing") or any(d["problems"] for d in doc.get("drives", []))
    sys.exit(EXIT_FAILURE if bad else EXIT_OK)


def _print(job: str, doc: dict, as_json: bool) -> None:
    if as_json:
        click.echo(json.dumps(doc, indent=2))
        return
    if job == "scan":
        for n, a in doc["nodes"].items():
            click.echo(f"node {n}: " + (f"axis {a}" if a else "answers, but no axis is configured on it"))
        for a, n in doc["missing"].items():
            click.echo(f"axis {a}: nothing answers on node {n}")
        return
    for d in doc["drives"]:
        i, f = d["identity"], d["facts"]
        click.echo(f"axis {d['axis']} (node {d['node']}): vendor 0x{i['vendor_id']:08X} product 0x{i['product_code']:08X} "
                   f"revision 0x{i['revision']:08X} serial {i['serial']}; modes 0x{f['supported_modes']:08X}, "
                   f"rated torque {f['rated_torque_mNm']} mN·m, {f['encoder_increments']} counts/rev, mode {f['mode']}")
        for p in d["problems"]:
            click.echo(f"  problem: {p}")
        for n in d["notes"]:
            click.echo(f"  {n}")


for _job, _help in (("scan", "Which nodes answer, and which configured axes do not."),
                    ("info", "Each drive's identity (0x1018), modes (0x6502), rated torque and resolution."),
                    ("check", "What stands between each drive and the configuration; exit 1 if anything."),
                    ("configure", "Write the PDO mapping, the cycle, CST, heartbeats and stop reactions; NMT start.")):
    def _command(config, axes, emulator, timeout, as_json, _job=_job):
        _run(_job, config, axes, emulator, timeout, as_json)
    _command.__doc__ = _help
    drives.command(_job, short_help=_help)(_options(_command))
