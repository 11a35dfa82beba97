"""Fuzz the configuration: one leaf of a preset changed at a time, as a file that names the preset
as its `base` (how a user edits one), loaded, and every configuration that loads run for a
moment in lock-step against the built-in emulator.

    python tests/fuzz_config.py [--preset motion-base-3dof] [--mutations 400] [--seed 1] [--json]

A changed value is a wrong type, a sign or an order of magnitude off, zero, NaN or infinity, an
empty string, table or array, or a scaled copy of the value it replaces. Checked: loading either
succeeds or raises ConfigError (which names the file, the key and what was expected), never
anything else; a configuration that loads runs without an exception escaping, every figure of
its summary is finite, no axis' peak torque exceeds its limit, and an axis that faulted says
why. tests/test_fuzz.py runs it small and seeded in CI.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from gateway.config.loader import ConfigError, _document, load_config  # noqa: E402
from gateway.resources import preset_path  # noqa: E402

VALUES = ("0", "-1", "1e9", "-1e9", "1e-9", "nan", "inf", "-inf", '"abc"', '""', "true", "[]", "{}", "[1, 2]",
          "2147483648", "-0.0", "3", "0.5", "1e300", "65535", "100000")
SCALES = (0.01, 0.1, 10.0, 100.0, -1.0)


def leaves(table: dict, path: tuple = ()) -> list[tuple[tuple, object]]:
    out = []
    for key, value in table.items():
        out += leaves(value, path + (key,)) if isinstance(value, dict) else [(path + (key,), value)]
    return out


def mutation(rng: random.Random, old: object) -> str:
    """A TOML value to put in place of `old`."""
    if rng.random() < 0.2 and isinstance(old, (int, float)) and not isinstance(old, bool):
        return repr(type(old)(old * rng.choice(SCALES)))
    return rng.choice(VALUES)


def overlay(preset: str, path: tuple, value: str) -> str:
    """A file based on the preset with the one leaf at `path` set to `value`."""
    text = f'base = "{preset}"\n'
    if len(path) > 1:
        text += "[" + ".".join(json.dumps(p) for p in path[:-1]) + "]\n"
    return text + f"{json.dumps(path[-1])} = {value}\n"


def run_briefly(cfg, seconds: float) -> dict:
    from gateway.runners.lifecycle import run_session, summary

    return summary(run_session(cfg, seconds, with_emulator=True, simulated=True), cfg)


def problems_of(cfg, doc: dict) -> list[str]:
    """What is wrong with a run's summary: non-finite figures, torque beyond a limit, a fault
    without a reason."""
    out = []
    for name, axis in doc["axes"].items():
        for key, value in axis.items():
            if isinstance(value, float) and not math.isfinite(value):
                out.append(f"{name}.{key} = {value}")
        limit = cfg.axes[name].limits.max_torque
        if axis["peak_torque"] > limit * (1.0 + 1e-9):
            out.append(f"{name}: peak torque {axis['peak_torque']:.1f} beyond its limit {limit:.1f} N·m")
        if axis["state"] == "fault" and not axis["fault"]:
            out.append(f"{name}: in fault without a reason")
    return out


def fuzz(mutations: int, seed: int = 1, preset: str = "motion-base-3dof", seconds: float = 0.5) -> dict:
    rng = random.Random(seed)
    targets = leaves(_document(preset_path(preset), []))
    counts = {"mutations": mutations, "refused": 0, "loaded": 0, "ran": 0, "faulted": 0}
    bugs: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(mutations):
            path, old = rng.choice(targets)
            value = mutation(rng, old)
            what = f"{'.'.join(path)} = {value} (was {old!r})"
            f = Path(tmp) / f"m{i}.toml"
            f.write_text(overlay(preset, path, value))
            try:
                cfg = load_config(f)
            except ConfigError:
                counts["refused"] += 1
                continue
            except Exception:
                bugs.append(f"loading {what}: {traceback.format_exc(limit=2)}")
                continue
            counts["loaded"] += 1
            try:
                doc = run_briefly(cfg, seconds)
            except Exception:
                bugs.append(f"running {what}: {traceback.format_exc(limit=3)}")
                continue
            counts["ran"] += 1
            counts["faulted"] += any(a["state"] == "fault" for a in doc["axes"].values())
            bugs += [f"running {what}: {p}" for p in problems_of(cfg, doc)]
    return {**counts, "preset": preset, "seed": seed, "bugs": bugs, "ok": not bugs}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="motion-base-3dof")
    ap.add_argument("--mutations", type=int, default=400)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=0.5, help="how long each configuration that loads runs")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    doc = fuzz(args.mutations, args.seed, args.preset, args.seconds)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"{doc['preset']}, seed {doc['seed']}: {doc['mutations']} mutations, {doc['refused']} refused with "
              f"a ConfigError, {doc['loaded']} loaded, {doc['ran']} ran ({doc['faulted']} with an axis faulted, "
              f"each with its reason); {len(doc['bugs'])} problems")
        for b in doc["bugs"]:
            print("  " + b)
    return 0 if doc["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
