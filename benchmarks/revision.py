"""Another revision of this checkout, for the benchmarks that measure against a baseline in the
same invocation: a temporary git worktree, removed afterwards."""

from __future__ import annotations

import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

ROOT = Path(__file__).resolve().parents[1]


class RevisionError(RuntimeError):
    pass


@contextmanager
def checked_out(rev: str) -> Iterator[Path]:
    """The tree of `rev` in a temporary worktree (raises RevisionError if git cannot check it out)."""
    with tempfile.TemporaryDirectory(prefix="lashgate-baseline-") as tmp:
        tree = Path(tmp) / "baseline"
        made = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree), rev],
                              capture_output=True, text=True)
        if made.returncode != 0:
            raise RevisionError(f"cannot check out {rev!r}: {made.stderr.strip()}")
        try:
            yield tree
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)
