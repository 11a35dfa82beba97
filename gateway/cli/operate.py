"""lashgate status, arm, park, estop, reset: talk to the running service over its Unix socket."""

from __future__ import annotations

import json
import sys
import time

import click

from gateway.cli.common import EXIT_FAILURE, EXIT_OK, Number, table
from gateway.config.schema import InputConfig

DEFAULT_SOCKET = InputConfig().status_socket

socket_option = click.option("--status-socket", "--socket", "socket_path", metavar="PATH", default=DEFAULT_SOCKET,
                             show_default=True,
                             help="The service's status socket (the same option as run's; --socket is an alias).")


def _ask(socket_path: str, cmd: str) -> dict:
    from gateway.runners.control_socket import ControlSocketError, request

    try:
        return request(socket_path, cmd)
    except ControlSocketError as exc:
        click.echo(f"lashgate: {exc}", err=True)
        sys.exit(EXIT_FAILURE)


def _mrad(v) -> str:
    return "-" if v is None else f"{v * 1e3:.3f}"


def _percent(v) -> str:
    return "-" if v is None else f"{v * 100:.0f}"


def _print_status(doc: dict) -> None:
    click.echo(f"machine {doc['state']}: {doc['reason']}  (t = {doc['time']:.1f} s)")
    rows = [[n, a["state"], _mrad(a["reference"]), _mrad(a["load_position"]), _mrad(a["motor_position"]),
             f"{a['torque']:.1f}", _mrad(a["backlash_estimate"]), _percent(a.get("compensation")),
             str(a["missed_cycles"]), str(a["alive_gaps"]), a["fault"] or ""] for n, a in doc["axes"].items()]
    click.echo(table(["axis", "state", "reference mrad", "load mrad", "motor mrad", "torque N·m", "play est. mrad",
                      "compensated %", "missed", "alive gaps", "fault"], rows))
    i, tm, b = doc["input"], doc["timing"], doc["bus"]
    age = "never" if i["age"] is None else f"{i['age'] * 1e3:.0f} ms ago"
    where = f"udp {doc['udp']['address']}" if doc["udp"]["address"] else "the bus"
    if i.get("signed_frames"):
        where += (f" (signed, session 0x{i['signed_frames']['session']:08X}, "
                  f"{i['signed_frames']['sessions_drawn']} drawn so far)")
    dropped = ", ".join(f"{n} {why.replace('_', ' ')}" for why, n in sorted(i["dropped"].items())) or "none"
    stream = ""
    if i.get("period"):
        stream = f"; {1.0 / i['period']:.1f} Hz"
        if i.get("latency"):
            stream += f", rebuilt by {i['interpolation']} {i['latency'] * 1e3:.1f} ms behind"
    click.echo(f"setpoints on {where}: {i['accepted']} taken, dropped: {dropped}, "
               f"{i['clipped']} clipped; last {age} ({'live' if i['fresh'] else 'not live'}){stream}")
    if i.get("last_refused"):
        click.echo(f"last refused: {i['last_refused']}")
    if i.get("exposure"):
        click.echo(f"WARNING: {i['exposure']}; arming is refused")
    timing = f"timing: {tm['cycles']} cycles, {tm['late_cycles']} late, lateness p99 {tm['lateness_p99_s'] * 1e6:.0f} µs, "
    if tm.get("simulated") or tm["latency_p99_s"] is None:
        timing += "frame in to out not measured (the built-in emulator, in simulated time)"
    else:
        timing += (f"frame in to out p50 {tm['latency_p50_s'] * 1e6:.0f} µs p99 {tm['latency_p99_s'] * 1e6:.0f} µs"
                   + (f", the job's work after each SYNC p99 {tm['after_sync_work_p99_s'] * 1e6:.0f} µs"
                      if tm.get("after_sync_work_p99_s") is not None else ""))
    click.echo(timing)
    if tm.get("lateness_before_fault_s") is not None:
        click.echo(f"in the second before the fault, cycles ran up to {tm['lateness_before_fault_s'] * 1e3:.1f} ms late")
    if doc.get("realtime"):
        click.echo("real-time: " + "; ".join(f"{k} {v}" for k, v in doc["realtime"].items()))
    click.echo(f"bus: {b['frames_sent']} sent, {b['frames_received']} received, {b['send_errors']} send errors, "
               f"{b['error_frames']} error frames, {b['bus_off']} bus-off, {b['bad_frames']} bad frames")
    if b.get("foreign_master_frames"):
        click.echo(f"another master on the bus: {b['foreign_master_frames']} frames, last: {b['last_foreign_master']}")
    for e in doc.get("events", [])[-5:]:
        click.echo(f"  {e}")


@click.command(short_help="Show the running service's machine and axis state.")
@socket_option
@click.option("--json", "as_json", is_flag=True, help="Print the status document as JSON.")
@click.option("--watch", type=Number(min=0.1), default=None, metavar="S",
              help="Refresh every S seconds until Ctrl-C.")
def status(socket_path: str, as_json: bool, watch: float | None) -> None:
    """State of the machine (parking, parked, running, estop, fault) and of each axis: reference,
    positions, torque, backlash estimate, counters; the motion input; timing and bus counters.
    Exits 1 when no service answers."""
    while True:
        doc = _ask(socket_path, "status")
        if as_json:
            click.echo(json.dumps(doc, indent=2))
        else:
            if watch and sys.stdout.isatty():
                click.clear()
            _print_status(doc)
        if not watch:
            break
        try:
            time.sleep(watch)
        except KeyboardInterrupt:
            break
    sys.exit(EXIT_OK)


def _action(cmd: str, text: str):
    @click.command(cmd, short_help=text,
                   help=text + " Exits 1 if the service refuses (the reply says why) or does not answer.")
    @socket_option
    @click.option("--json", "as_json", is_flag=True, help="Print the reply as JSON.")
    def command(socket_path: str, as_json: bool) -> None:
        reply = _ask(socket_path, cmd)
        if as_json:
            click.echo(json.dumps(reply))
        elif reply.get("ok"):
            click.echo(f"{cmd}: ok, machine {reply['state']} ({reply.get('reason', '')})")
        else:
            click.echo(f"lashgate {cmd}: refused: {reply.get('error')}", err=True)
        sys.exit(EXIT_OK if reply.get("ok") else EXIT_FAILURE)

    return command


arm = _action("arm", "Arm motion: from parked, with a live motion input, follow the setpoints.")
park = _action("park", "Park: bring the cabin to its park position at park speed and hold it.")
estop = _action("estop", "Emergency stop: every axis to zero torque with Enable off at once; latched.")
reset = _action("reset", "Clear an e-stop or a fault: re-enable the drives and park.")
