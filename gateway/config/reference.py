"""The configuration reference, read from the schema's own metadata (units, bounds, defaults, meaning).

`reference()` walks MachineConfig and every registered controller's config and yields one entry
per key, so the reference can never disagree with what the loader accepts.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from typing import Iterator, get_args, get_origin, get_type_hints

from gateway.config.schema import AxisConfig, ControllerConfig, MachineConfig, largest_magnitude


@dataclass(frozen=True)
class Key:
    section: str  # e.g. "[axis.NAME.drive]"
    name: str
    kind: str  # number, whole number, string, one of ..., array of tables, ...
    unit: str
    default: str  # "" when required
    bounds: str
    doc: str


def _kind(hint) -> str:
    origin, args = get_origin(hint), get_args(hint)
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return _kind([a for a in args if a is not type(None)][0]) + " (optional)"
    if origin is tuple:
        inner = args[0]
        return "array of tables" if dataclasses.is_dataclass(inner) else f"array of {_kind(inner)}s"
    return {float: "number", int: "whole number", str: "string", bool: "true/false"}.get(hint, getattr(
        hint, "__name__", str(hint)))


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        return "" if f.default is None else repr(f.default)
    if f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        return "" if dataclasses.is_dataclass(value) else repr(value)
    return ""


def _bounds(meta, hint) -> str:
    """The bounds the loader holds a number to: its own, and the largest magnitude any may have
    where its own upper bound is not lower."""
    parts = []
    for key, sign in (("ge", ">="), ("gt", ">"), ("le", "<=")):
        if meta.get(key) is not None:
            parts.append(f"{sign} {meta[key]:g}")
    magnitude = largest_magnitude(hint)
    if magnitude is not None and (meta.get("le") is None or meta["le"] > magnitude[0]):
        largest, written = magnitude
        low = max((meta[k] for k in ("ge", "gt") if meta.get(k) is not None), default=None)
        parts.append(f"<= {written}" if low is not None and low >= -largest else f"magnitude <= {written}")
    return ", ".join(parts)


def _walk(cls, path: str, label: str = "") -> Iterator[Key]:
    """The keys of one section (`path` like "axis.NAME.drive", "" for the top level) and its subsections."""
    section = (f"[{path}]" if path else "") + label
    hints = get_type_hints(cls)
    nested = []
    for f in dataclasses.fields(cls):
        hint, meta = hints[f.name], f.metadata
        if hint is ControllerConfig:
            yield Key(section, f.name, "a controller table, or the name of a [controllers.NAME] table", "", "",
                      "", meta.get("doc", "") + " (see the controller sections below)")
            continue
        if get_origin(hint) is dict:
            continue  # [axis.NAME] and [controllers.NAME]: walked by reference()
        if dataclasses.is_dataclass(hint):
            nested.append((hint, f"{path}.{f.name}" if path else f.name))
            continue
        origin = get_origin(hint)
        if origin is tuple and dataclasses.is_dataclass(get_args(hint)[0]):
            yield Key(section, f.name, "array of tables", "", "", "", meta.get("doc", ""))
            nested.append((get_args(hint)[0], f"[{path}.{f.name}]"))
            continue
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        yield Key(section, f.name, _kind(hint), meta.get("unit", ""), "required" if required else _default(f),
                  _bounds(meta, hint), meta.get("doc", ""))
    for sub, name in nested:
        yield from _walk(sub, name, label)


def reference() -> Iterator[Key]:
    """Every key of a machine configuration, section by section."""
    from gateway.control.registry import controller_kinds

    yield Key("", "base", "string", "", "", "", "a preset's name or a .toml file (relative to this one) that this "
              "file's keys are laid over, table by table (read by the file loader)")
    yield from _walk(MachineConfig, "")
    yield from _walk(AxisConfig, "axis.NAME")
    for kind in controller_kinds().values():
        yield from _walk(kind.config, "axis.NAME.controller", f" with type = {kind.type!r}")

