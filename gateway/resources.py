"""Where the shipped data files live: the DBC and the machine presets.

In a wheel they are packed under gateway/_data (see pyproject.toml); in a source checkout or an
editable install they are read from the top-level dbc/ and config/ folders.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CANDIDATES = {
    "dbc": (_PACKAGE / "_data" / "dbc", _PACKAGE.parent / "dbc"),
    "config": (_PACKAGE / "_data" / "config", _PACKAGE.parent / "config"),
}


def data_dir(kind: str) -> Path:
    for candidate in _CANDIDATES[kind]:
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"lashgate data folder {kind!r} not found (looked in "
                            + ", ".join(str(c) for c in _CANDIDATES[kind]) + ")")


def dbc_path() -> Path:
    return data_dir("dbc") / "lashgate.dbc"


def preset_path(name: str) -> Path:
    """A preset by name ('motion-base-3dof') or file name ('motion-base-3dof.toml')."""
    stem = name[:-5] if name.endswith(".toml") else name
    return data_dir("config") / f"{stem}.toml"


def preset_names() -> list[str]:
    return sorted(p.stem for p in data_dir("config").glob("*.toml"))
