"""The lashgate command line."""

from __future__ import annotations

import click

from gateway import __version__
from gateway.build_info import describe
from gateway.cli.analyze import analyze
from gateway.cli.bench import bench
from gateway.cli.busload import busload
from gateway.cli.config_cmd import config
from gateway.cli.emulate import emulate
from gateway.cli.monitor import monitor, record
from gateway.cli.identify import identify
from gateway.cli.plot import plot
from gateway.cli.replay import replay
from gateway.cli.operate import arm, estop, park, reset, status
from gateway.cli.run import run
from gateway.cli.drives import drives
from gateway.cli.latency import latency_test
from gateway.cli.send_motion import send_motion
from gateway.cli.tune import tune


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="lashgate", message="%(prog)s %(version)s\n" + describe())
@click.option("--verbose", "-v", count=True, help="More log messages: -v info, -vv debug (to stderr).")
@click.option("--quiet", "-q", is_flag=True, help="Log errors only.")
def main(verbose: int, quiet: bool) -> None:
    """lashgate: CAN-bus drive gateway with backlash compensation for motion-base simulators.

    \b
    Quick start:
      lashgate run                      the default 3-axis machine against the built-in emulator
      lashgate bench --list             lock-step scenarios from the papers
      lashgate config check FILE        validate a machine configuration
      lashgate analyze limit-cycles     describing-function prediction of backlash limit cycles
      lashgate tune                     search the compensator's parameters over the motion library
      lashgate run --input-port 4321    the service: parks, then follows motion software after `lashgate arm`
      lashgate status                   the running service's state (also arm, park, estop, reset)

    Exit codes: 0 ok, 1 runtime failure, 2 usage or configuration error.

    Shell completion (commands, options, preset and scenario names), e.g. for bash:
      eval "$(_LASHGATE_COMPLETE=bash_source lashgate)"     (zsh_source, fish_source alike)
    """
    import logging

    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="lashgate %(levelname)s %(name)s: %(message)s")
    logging.getLogger().setLevel(level)  # also when a host (a test, an embedding) configured logging first
    for noisy in ("canopen", "can"):
        logging.getLogger(noisy).setLevel(max(level, logging.WARNING) if verbose < 2 else level)


main.add_command(run)
main.add_command(emulate)
main.add_command(drives)
main.add_command(latency_test)
main.add_command(bench)
main.add_command(config)
main.add_command(analyze)
main.add_command(tune)
for _cmd in (status, arm, park, estop, reset, send_motion, busload, monitor, record, replay, plot, identify):
    main.add_command(_cmd)
