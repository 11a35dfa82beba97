"""Scenarios: named lock-step experiments. Each returns the bench JSON document.

    {"scenario": NAME, "description": ..., "runs": [{"controller": ..., "plant": "backlash"|"twin",
      ..., "metrics": {...}}], ...}

A scenario registers itself with @scenario; `lashgate bench --list` lists the registry.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Callable

SCENARIOS: dict[str, "Scenario"] = {}


class ScenarioRefused(ValueError):
    """A scenario that cannot run on the machine it was given, with the reason."""


@dataclass(frozen=True)
class Scenario:
    name: str
    summary: str
    run: Callable[[Callable[[str], None]], dict]  # progress(text) -> result document
    plot: Callable[[dict, str], None] | None = None  # (result with traces, png path)
    text: Callable[[dict], str] | None = None  # the human report, where the run table would not do
    takes_machine: bool = False  # runs on `lashgate bench --config`'s machine when one is given
    draws_motions: bool = False  # draws its motions with `lashgate bench --seed` when one is given


def scenario(name: str, summary: str, plot: Callable | None = None, text: Callable | None = None,
             takes_machine: bool = False, draws_motions: bool = False):
    def register(fn):
        SCENARIOS[name] = Scenario(name, summary, fn, plot, text, takes_machine, draws_motions)
        return fn
    return register


def to_json(result: dict) -> str:
    """The public document: everything but the traces kept for plots, in a stable order."""
    public = {k: v for k, v in result.items() if not k.startswith("_")}
    return json.dumps(public, indent=2, allow_nan=False, default=float)
