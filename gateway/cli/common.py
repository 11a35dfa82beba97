"""What every subcommand shares: resolving --config, turning errors into exit codes, tables."""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import click

from gateway.config import ConfigError, MachineConfig, load_config, load_preset
from gateway.resources import preset_names, preset_path

DEFAULT_MACHINE = "motion-base-3dof"

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2


class Number(click.FloatRange):
    """A float option within its range and finite: click's FloatRange lets "nan" through every
    bound (each comparison with NaN is false) and "inf" through a bound on one side only, and
    either would reach a duration, a rate or an amplitude as a run that never ends, a flood or a
    silent empty answer."""

    def convert(self, value, param, ctx):
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


def resolve_config(value: str | None) -> MachineConfig:
    """A config file path, or the name of a shipped preset; the default machine when None."""
    try:
        if value is None:
            return load_preset(DEFAULT_MACHINE)
        path = Path(value)
        if path.exists() or path.suffix == ".toml" and not preset_path(path.name).exists():
            return load_config(path)
        if preset_path(value).exists():
            return load_preset(value)
        raise ConfigError(value, "", "no such file, and not a preset (presets: " + ", ".join(preset_names()) + ")")
    except ConfigError as exc:
        fail_usage(str(exc))


def fail_usage(message: str):
    click.echo(f"lashgate: config error: {message}", err=True)
    sys.exit(EXIT_USAGE)


def fail_runtime(message: str):
    click.echo(f"lashgate: error: {message}", err=True)
    sys.exit(EXIT_FAILURE)


def fail_core(exc: Exception):
    """A core raised and the runner cut the drives (gateway.runners.realtime.CoreFailure)."""
    fail_runtime(f"{exc}; every drive was sent zero torque with Enable=0")


def complete_config(ctx, param, incomplete: str):
    """Shell completion of --config: the presets, then TOML files (the shell completes paths)."""
    from click.shell_completion import CompletionItem

    from gateway.resources import preset_names

    names = [CompletionItem(n) for n in preset_names() if n.startswith(incomplete)]
    return names + [CompletionItem(incomplete, type="file")]


config_option = click.option(
    "--config", "-c", "config", metavar="FILE|PRESET", default=None, shell_complete=complete_config,
    help=f"Machine configuration: a TOML file or a preset name. Default: the embedded {DEFAULT_MACHINE}.")


def table(headers: list[str], rows: list[list[str]]) -> str:
    """A plain text table, numbers right-aligned."""
    widths = [max(len(str(x)) for x in col) for col in zip(headers, *rows)]

    def fmt(cells: list[str]) -> str:
        out = []
        for i, (c, w) in enumerate(zip(cells, widths)):
            c = str(c)
            numeric = c[:1].isdigit() or c[:1] in "-+." and c[1:2].isdigit()
            out.append(c.rjust(w) if numeric and i else c.ljust(w))
        return "  ".join(out).rstrip()

    lines = [fmt(headers), "  ".join("-" * w for w in widths)]
    lines += [fmt(r) for r in rows]
    return "\n".join(lines)


@contextmanager
def stop_on_signals(stop: threading.Event):
    """SIGINT and SIGTERM set `stop` (the run then ends in its safe way) instead of killing us."""
    def request_stop(signum, frame):
        stop.set()

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def check_log_path(ctx, param, value: Path | None) -> Path | None:
    """Click callback: a log file python-can can write, judged by its extension (also e.g. .asc.gz)."""
    if value is None:
        return None
    check_output_dir(ctx, param, value)
    from can.io.logger import MESSAGE_WRITERS

    suffixes = value.suffixes[-2:] if value.suffix == ".gz" else value.suffixes[-1:]
    suffix = suffixes[0].lower() if suffixes else ""
    if suffix not in MESSAGE_WRITERS:
        known = ", ".join(sorted(k for k in MESSAGE_WRITERS if k))
        raise click.BadParameter(f"python-can writes no {suffix or 'extension-less'!s} logs; use one of {known}")
    return value


def check_output_dir(ctx, param, value):
    """Click callback of a file a command writes: its directory must exist, checked before the
    work (a long search, run or identification is not lost to a mistyped path at its end)."""
    if value is not None and not Path(value).parent.is_dir():
        raise click.BadParameter(f"no directory {Path(value).parent}")
    return value


def write_picture(draw, path) -> None:
    """draw(path) writes a picture; a file that cannot be written is a one-line runtime failure."""
    try:
        draw(str(path))
    except OSError as exc:
        fail_runtime(f"cannot write {path}: {exc.strerror or exc}")


def frames_for(bus, duration: float, stop: threading.Event):
    """The frames a bus delivers until `duration` s have passed (0: no limit) or `stop` is set;
    None for a quiet 50 ms, so the caller can refresh."""
    t0 = time.monotonic()
    while not stop.is_set() and (not duration or time.monotonic() - t0 < duration):
        yield bus.recv(timeout=0.05)


def recording(file) -> list:
    """Every frame of a recording python-can can read (.log, .asc, .blf, .csv, ...), or a one-line
    runtime failure naming the file (an empty, truncated or foreign file is not a traceback)."""
    import struct

    import can

    errors: tuple = (OSError, ValueError, NotImplementedError, EOFError, struct.error, UnicodeDecodeError)
    blf_error = getattr(getattr(can.io, "blf", None), "BLFParseError", None)
    if blf_error is not None:
        errors += (blf_error,)
    try:
        return list(can.LogReader(str(file)))
    except errors as exc:
        fail_runtime(f"cannot read {file}: {exc or type(exc).__name__} (not a recording python-can reads?)")


@contextmanager
def seconds_bar(duration: float, label: str):
    """A progress bar over `duration` seconds; yields the callback a job calls with its time."""
    with click.progressbar(length=int(duration), label=label, file=sys.stderr) as bar:
        shown = [0]

        def progress(t: float) -> None:
            if int(t) > shown[0]:
                bar.update(int(t) - shown[0])
                shown[0] = int(t)

        yield progress
