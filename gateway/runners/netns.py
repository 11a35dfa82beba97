"""The loopback of a private network namespace (`unshare --net`) made fit for python-can's
udp_multicast: up, multicast on, a route for 224.0.0.0/4. Used by the cross-process tests and
benchmarks; never run it in the machine's own namespace."""

from __future__ import annotations

import subprocess

COMMANDS = (["ip", "link", "set", "lo", "multicast", "on"], ["ip", "link", "set", "lo", "up"],
            ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"])


def prepare_loopback() -> None:
    for cmd in COMMANDS:
        subprocess.run(cmd, check=True)
