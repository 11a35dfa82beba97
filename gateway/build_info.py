"""How this installation's control path was built: compiled with mypyc, or pure Python and why.

A wheel's build (.build/compile_hook.py) compiles the per-cycle modules from the same sources and
notes the outcome in gateway/_build.json; a source checkout or an editable install has no such
note and runs its sources.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
from pathlib import Path

_NOTE = Path(__file__).resolve().parent / "_build.json"
# what a wheel is built from (the packages, the DBC, the presets), for source_digest; not what a
# build or a run leaves beside it
_PACKAGES, _DATA = ("gateway", "emulator"), ("dbc/lashgate.dbc", "config")
_NOT_SOURCE = ("__pycache__", "_data")


def source_digest(root: Path) -> str:
    """sha256 over every file a wheel is built from in the checkout at `root` (path and content),
    so an installation can tell whether it was built from exactly these sources. The build hook
    loads this module by its path, so it needs nothing but the standard library."""
    files = []
    for top in _PACKAGES + _DATA:
        path = root / top
        found = [path] if path.is_file() else sorted(path.rglob("*"))
        for f in found:
            inside = f.relative_to(root)
            if (f.is_file() and not any(part in _NOT_SOURCE for part in inside.parts)
                    and f.suffix not in (".pyc", ".so") and f.name != _NOTE.name):
                files.append((inside.as_posix(), f))
    h = hashlib.sha256()
    for name, f in files:
        h.update(name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def built_from(info: dict, root: Path) -> bool:
    """The installation `info` describes was built from the checkout at `root`, as it stands."""
    return info.get("source_digest") is not None and info["source_digest"] == source_digest(root)


def build_info() -> dict:
    """{"compiled": [module names], "pure": None or why-kind, "why_not": None or a sentence,
    "loaded": the compiled modules that import as extensions here}."""
    try:
        info = json.loads(_NOTE.read_text())
    except FileNotFoundError:
        info = {"compiled": [], "pure": "source", "why_not": "a source checkout or an editable install runs its sources"}
    except (OSError, ValueError) as exc:
        info = {"compiled": [], "pure": "unknown", "why_not": f"{_NOTE} is unreadable: {exc}"}
    info["loaded"] = [name for name in info.get("compiled", []) if _is_extension(name)]
    return info


def _is_extension(name: str) -> bool:
    spec = importlib.util.find_spec(name)
    origin = spec.origin if spec is not None else None
    return origin is not None and origin.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))


def runs_compiled(info: dict) -> bool:
    """The build compiled its modules and every one of them loads compiled here."""
    compiled = info.get("compiled", [])
    return bool(compiled) and info["loaded"] == compiled


def describe(info: dict | None = None) -> str:
    """One line for people: what runs each cycle."""
    info = build_info() if info is None else info
    compiled, loaded = info.get("compiled", []), info["loaded"]
    if runs_compiled(info):
        return f"control path: compiled with mypyc ({len(compiled)} modules)"
    if compiled:
        return (f"control path: only {len(loaded)} of its {len(compiled)} compiled modules load as compiled "
                "(a source file shadows the build?)")
    return f"control path: pure Python ({info.get('why_not')})"
