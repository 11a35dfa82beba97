"""`lashgate run` as the service: supervised, with motion input and the status socket."""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import click

from gateway.axis import AxisState
from gateway.cli.common import EXIT_FAILURE, EXIT_OK, fail_core, fail_runtime, stop_on_signals
from gateway.machine import MachineState
from gateway.runners.bus import BusOpenError
from gateway.runners.control_socket import ControlSocketError
from gateway.cli.summary import print_summary
from gateway.runners.daemon import run_daemon
from gateway.runners.lifecycle import emulator_note, summary
from gateway.runners.metrics_server import MetricsOpenError
from gateway.runners.realtime import CoreFailure
from gateway.runners.session import LogOpenError
from gateway.runners.udp_input import UdpInputError


class _StateLine:
    """A status line when the machine state changes, and every 10 s."""

    def __init__(self):
        self.last = None
        self.next = 0.0

    def __call__(self, t: float, core) -> None:
        sup = core.supervisor
        if sup.state == self.last and t < self.next:
            return
        self.last, self.next = sup.state, t + 10.0
        inp = core.input
        click.echo(f"t={t:7.1f} s machine {sup.state.value}: {sup.reason} | setpoints {inp.accepted} taken, "
                   f"{inp.dropped_total} dropped", err=True)


def run_service(cfg, duration: float | None, *, with_emulator: bool, as_json: bool, log_path: Path | None,
                log_max_bytes: int, status_socket: str | None) -> None:
    click.echo(f"lashgate: {cfg.name}: {len(cfg.axes)} axes at {cfg.cycle_hz:g} Hz on {cfg.bus.interface}:"
               f"{cfg.bus.channel}" + emulator_note(cfg, with_emulator)
               + (f"; setpoints on udp {cfg.input.host}:{cfg.input.port}" if cfg.input.port else
                  "; setpoints from SETPOINT frames on the bus")
               + (f"; status socket {status_socket}" if status_socket else "")
               + (f"; metrics on http://{cfg.metrics.host}:{cfg.metrics.port}/metrics" if cfg.metrics.port else ""),
               err=True)
    from gateway.motion.setpoint_input import exposure

    why = exposure(cfg.input, cfg.input.key_file is not None)
    if why is not None:
        click.echo(f"lashgate: WARNING: {why}; arming is refused until that changes"
                   + ("" if cfg.input.source == "can" else " (datagrams from other hosts are refused meanwhile)"),
                   err=True)
    stop = threading.Event()
    started = time.monotonic()
    with stop_on_signals(stop):
        try:
            result = run_daemon(cfg, duration, with_emulator=with_emulator, status_socket=status_socket,
                                log_path=log_path, log_max_bytes=log_max_bytes, stop=stop,
                                progress=None if as_json else _StateLine())
        except (BusOpenError, LogOpenError, UdpInputError, ControlSocketError, MetricsOpenError) as exc:
            fail_runtime(str(exc))
        except CoreFailure as exc:
            fail_core(exc)
    sup, inp = result.core.supervisor, result.core.input
    doc = summary(result, cfg)
    # the state the run ended in: the one the final stop found
    state, reason = sup.stopped_from or (sup.state, sup.reason)
    doc.update({"wall_s": time.monotonic() - started, "machine_state": state.value,
                    "machine_reason": reason, "parked_on_stop": result.parked_on_stop,
                    "events": [f"{t:.3f} {e}" for t, e in sup.events],
                    "input": {"accepted": inp.accepted, "dropped": dict(inp.dropped), "clipped": inp.clipped}})
    if as_json:
        click.echo(json.dumps(doc, indent=2))
    else:
        print_summary(doc, result.gateway)
        click.echo(f"machine: {state.value} ({reason}), then stopped; parked on stop: "
                   f"{'yes' if result.parked_on_stop else 'no'}; setpoints {inp.accepted} taken, "
                   f"{inp.dropped_total} dropped" + (" (" + ", ".join(f"{n} {why.replace('_', ' ')}" for why, n in
                                                       sorted(inp.dropped.items())) + ")" if inp.dropped else ""))
        if inp.last_refused:
            click.echo(f"last refused datagram: {inp.last_refused}")
    faulted = state == MachineState.FAULT or any(a.state == AxisState.FAULT for a in result.gateway.axes.values())
    sys.exit(EXIT_FAILURE if faulted else EXIT_OK)
