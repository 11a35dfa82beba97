"""Golden check of the bench: every scenario's JSON saved from one tree, compared from another.

    python tests/golden_bench.py save DIR [--tree SRC]      # e.g. a checkout of the last release
    python tests/golden_bench.py compare DIR [--tree SRC]   # this tree against the saved documents

A refactoring must leave every scenario's figures as they were, to the last digit or two of a
float (relative 1e-9 by default): `compare` prints each difference beyond it and exits 1 if there
is one. A scenario's "description" (its prose) is not compared, everything else is. Scenarios run in parallel, one process each, with the tree's own code (--tree puts SRC
first on the import path).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def scenario_names(tree: Path) -> list[str]:
    code = "import gateway.bench.scenarios; from gateway.bench.scenario import SCENARIOS; print(' '.join(SCENARIOS))"
    out = subprocess.run([sys.executable, "-c", code], env=_env(tree), capture_output=True, text=True, check=True)
    return out.stdout.split()


def _env(tree: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(tree) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def run_scenario(tree: Path, name: str) -> dict:
    code = ("import sys, gateway.bench.scenarios; from gateway.bench.scenario import SCENARIOS, to_json; "
            f"print(to_json(SCENARIOS[{name!r}].run(lambda text: None)))")
    out = subprocess.run([sys.executable, "-c", code], env=_env(tree), capture_output=True, text=True, cwd=tree)
    if out.returncode:
        raise RuntimeError(f"{name}: exit {out.returncode}\n{out.stderr[-2000:]}")
    return json.loads(out.stdout)


def differences(a, b, rel: float, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}: only in the saved document" for k in a.keys() - b.keys()]
        out += [f"{path}/{k}: new" for k in b.keys() - a.keys()]
        for k in a.keys() & b.keys():
            if k != "description":
                out += differences(a[k], b[k], rel, f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items saved, {len(b)} now"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, rel, f"{path}[{i}]")]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if math.isclose(a, b, rel_tol=rel, abs_tol=1e-12):
            return []
        return [f"{path}: {a!r} saved, {b!r} now"]
    return [] if a == b else [f"{path}: {a!r} saved, {b!r} now"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=("save", "compare"))
    ap.add_argument("directory", type=Path)
    ap.add_argument("--tree", type=Path, default=HERE, help="the source tree to run (default: this one)")
    ap.add_argument("--rel", type=float, default=1e-9, help="relative tolerance of compare (default 1e-9)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    tree = args.tree.resolve()
    names = scenario_names(tree)
    args.directory.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(args.jobs) as pool:
        results = dict(zip(names, pool.map(lambda n: run_scenario(tree, n), names)))
    failed = 0
    for name, doc in results.items():
        path = args.directory / f"{name}.json"
        if args.action == "save":
            path.write_text(json.dumps(doc, indent=2) + "\n")
            print(f"{name}: saved {path}")
            continue
        if not path.exists():
            print(f"{name}: no saved document {path}")
            failed += 1
            continue
        diffs = differences(json.loads(path.read_text()), doc, args.rel)
        print(f"{name}: {'identical' if not diffs else f'{len(diffs)} differences'}")
        for d in diffs[:20]:
            print(f"    {d}")
        failed += bool(diffs)
    if args.action == "compare":
        print(f"{len(results) - failed} of {len(results)} scenarios unchanged (relative {args.rel:g})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
