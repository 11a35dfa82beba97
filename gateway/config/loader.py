"""Load a machine configuration from TOML into the typed objects of schema.py.

Every error names the file, the key and what was expected. `[axis_defaults]` is merged under
every `[axis.NAME]` table (the axis' own values win), so identical axes are written once.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from gateway.config.schema import (AxisConfig, AxisModelConfig, ControllerConfig, MachineConfig,
                                   largest_magnitude)
from gateway.protocol.model import TORQUE_PERMILLE
from gateway.protocol.profiles import PROFILES, id_collisions, profile
from gateway.resources import preset_names, preset_path


class ConfigError(ValueError):
    """A configuration that cannot be used. Names the file, the key and what was expected."""

    def __init__(self, source: str, key: str, message: str):
        self.source, self.key, self.message = source, key, message
        super().__init__(f"{source}: {key}: {message}" if key else f"{source}: {message}")


def _deep_merge(base: dict, top: dict) -> dict:
    out = dict(base)
    for k, v in top.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    return f"{value!r}"


class _Builder:
    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, message: str):
        raise ConfigError(self.source, key, message)

    def build(self, cls: type, table: Any, key: str):
        if not isinstance(table, dict):
            self.fail(key, f"expected a table, got {_describe(table)}")
        hints = get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(table) - set(fields))
        if unknown:
            where = f"{key}.{unknown[0]}" if key else unknown[0]
            self.fail(where, f"unknown key (known here: {', '.join(sorted(fields))})")
        kwargs = {}
        for name, f in fields.items():
            sub = f"{key}.{name}" if key else name
            if name in table:
                kwargs[name] = self.value(hints[name], table[name], sub, f.metadata)
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                unit = f.metadata.get("unit")
                what = f.metadata.get("doc", "a value")
                self.fail(sub, f"missing; expected {what}" + (f" in {unit}" if unit else ""))
        return cls(**kwargs)

    def value(self, hint: Any, value: Any, key: str, meta: typing.Mapping):
        if hint is ControllerConfig:
            from gateway.control.registry import RegistryError, controller_kinds

            try:
                kinds = controller_kinds()
            except RegistryError as exc:
                self.fail(key, str(exc))
            return self.tagged([k.config for k in kinds.values()], value, key)
        origin = get_origin(hint)
        args = get_args(hint)
        if origin in (Union, types.UnionType):
            options = [a for a in args if a is not type(None)]
            if len(options) > 1 and all(dataclasses.is_dataclass(a) for a in options):
                return self.tagged(options, value, key)
            return self.value(options[0], value, key, meta)  # Optional[X]: absence is the None
        if origin is Literal:
            if value not in args:
                self.fail(key, f"expected one of {', '.join(map(repr, args))}, got {_describe(value)}")
            return value
        if origin is tuple:
            if not isinstance(value, list):
                self.fail(key, f"expected an array, got {_describe(value)}")
            return tuple(self.value(args[0], v, f"{key}[{i}]", meta) for i, v in enumerate(value))
        if origin is dict:
            if not isinstance(value, dict):
                self.fail(key, f"expected a table, got {_describe(value)}")
            return {k: self.value(args[1], v, f"{key}.{k}", meta) for k, v in value.items()}
        if dataclasses.is_dataclass(hint):
            return self.build(hint, value, key)
        return self.scalar(hint, value, key, meta)

    def tagged(self, options: list[type], value: Any, key: str):
        by_tag = {get_type_hints(o)["type"].__args__[0]: o for o in options}
        if not isinstance(value, dict):
            self.fail(key, f"expected a table, got {_describe(value)}")
        tag = value.get("type")
        if not isinstance(tag, str) or tag not in by_tag:
            self.fail(f"{key}.type", f"expected one of {', '.join(map(repr, by_tag))}, got {_describe(tag)}")
        return self.build(by_tag[tag], value, key)

    def scalar(self, hint: Any, value: Any, key: str, meta: typing.Mapping):
        unit = meta.get("unit") or ""
        in_unit = f" in {unit}" if unit and unit != "1" else ""
        if hint is bool:
            if not isinstance(value, bool):
                self.fail(key, f"expected true or false, got {_describe(value)}")
            return value
        if hint is str:
            if not isinstance(value, str):
                self.fail(key, f"expected a string, got {_describe(value)}")
            return value
        if hint is int:
            if isinstance(value, bool) or not isinstance(value, int):
                self.fail(key, f"expected a whole number{in_unit}, got {_describe(value)}")
        elif hint is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                self.fail(key, f"expected a number{in_unit}, got {_describe(value)}")
            value = float(value)
            if not math.isfinite(value):
                self.fail(key, f"expected a finite number{in_unit}, got {value!r}")
        else:  # pragma: no cover - a schema type the loader does not know
            self.fail(key, f"unsupported schema type {hint!r}")
        largest, written = largest_magnitude(hint)
        if abs(value) > largest:
            self.fail(key, f"expected a magnitude <= {written}{in_unit} (the largest any number may have), got {value!r}")
        ge, gt, le = meta.get("ge"), meta.get("gt"), meta.get("le")
        if ge is not None and value < ge:
            self.fail(key, f"expected a value >= {ge:g}{in_unit}, got {value!r}")
        if gt is not None and value <= gt:
            self.fail(key, f"expected a value > {gt:g}{in_unit}, got {value!r}")
        if le is not None and value > le:
            self.fail(key, f"expected a value <= {le:g}{in_unit}, got {value!r}")
        return value


def cue_extent(cue) -> tuple[float, float]:
    """Bounds of a position cue: offset + Σ a·(sin(ωt + φ) − sin φ), faded in from zero."""
    low = sum(s.amplitude * (-1.0 - math.sin(s.phase)) for s in cue.sines)
    high = sum(s.amplitude * (1.0 - math.sin(s.phase)) for s in cue.sines)
    return cue.offset + min(low, 0.0), cue.offset + max(high, 0.0)


def _check_profiles(cfg: MachineConfig, b: _Builder) -> None:
    """Each axis' drive profile exists, addresses its node, and no two give a frame ID two meanings."""
    known = []
    for name, ax in cfg.axes.items():
        try:
            nodes = profile(ax.drive.profile).protocol.nodes
        except KeyError as exc:
            b.fail(f"axis.{name}.drive.profile", exc.args[0])
            continue
        if ax.node not in nodes:
            b.fail(f"axis.{name}.node", f"expected a node from {nodes.start} to {nodes.stop - 1} on the "
                   f"{ax.drive.profile} profile, got {ax.node!r}")
            continue
        if ax.encoder.has_load_encoder and not profile(ax.drive.profile).load_encoder:
            b.fail(f"axis.{name}.encoder.load_counts_per_rev", f"the {ax.drive.profile} profile carries one encoder: "
                   "expected 0 (no load encoder)")
        known.append((name, ax.drive.profile, ax.node))
    for problem in id_collisions(known):
        b.fail("axis", problem)
    for name in {p for _, p, _ in known}:
        if cfg.input.source == "can" and not any(m.name == "SETPOINT" for m in profile(name).protocol.messages):
            b.fail("input.source", f"setpoints over CAN are lashgate's SETPOINT frames, which the {name} "
                   "profile does not have; use the UDP input (input.source = \"udp\")")
    if len({p for _, p, _ in known}) > 1:
        b.fail("axis", "every axis must speak the same drive profile for now (the cyclic path runs one); got "
               + ", ".join(f"{n}: {p}" for n, p, _ in known))


def _check_machine(cfg: MachineConfig, b: _Builder) -> None:
    from gateway.control.registry import controller_kind

    if not cfg.axes:
        b.fail("axis", "expected at least one [axis.NAME] table")
    import can

    if cfg.bus.interface not in can.VALID_INTERFACES:
        b.fail("bus.interface", f"expected a python-can interface ({', '.join(sorted(can.VALID_INTERFACES))}), "
               f"got {cfg.bus.interface!r}")
    if cfg.bus.sync == "kernel":
        if cfg.bus.interface != "socketcan":
            b.fail("bus.sync", f"\"kernel\" needs SocketCAN's broadcast manager (bus.interface = \"socketcan\"), "
                   f"got interface {cfg.bus.interface!r}")
        unsynced = sorted({ax.drive.profile for ax in cfg.axes.values()
                           if ax.drive.profile in PROFILES and not PROFILES[ax.drive.profile].synchronous})
        if unsynced:
            b.fail("bus.sync", f"\"kernel\" sends the SYNC the drives answer; the {', '.join(unsynced)} profile has "
                   "none (its drives report at their own rate): expected \"gateway\"")
    if cfg.input.source == "can" and cfg.input.port:
        b.fail("input.port", f"input.source = \"can\" takes SETPOINT frames on the bus, not datagrams: expected 0 "
               f"(no UDP listener), got {cfg.input.port}")
    nodes: dict[int, str] = {}
    for name, ax in cfg.axes.items():
        if ax.node in nodes:
            b.fail(f"axis.{name}.node", f"node {ax.node} is already used by axis {nodes[ax.node]!r}")
        nodes[ax.node] = name
    _check_profiles(cfg, b)
    for name, ax in cfg.axes.items():
        k = f"axis.{name}"
        permille = profile(ax.drive.profile).protocol.bounds_of(TORQUE_PERMILLE)  # None: a float torque
        wire_factor = permille[1] * 1e-3 if permille else math.inf
        wire_max = wire_factor * ax.drive.rated_torque
        if ax.drive.peak_torque > wire_max:
            b.fail(f"{k}.drive.peak_torque", f"expected at most {wire_max:g} N·m ({wire_factor:g} x rated_torque, "
                   f"the range of TargetTorque), got {ax.drive.peak_torque!r}")
        if ax.limits.max_torque > ax.drive.peak_torque:
            b.fail(f"{k}.limits.max_torque", f"expected at most the drive's peak_torque "
                   f"{ax.drive.peak_torque:g} N·m, got {ax.limits.max_torque!r}")
        if ax.watchdog.feedback_timeout < 2.0 / cfg.cycle_hz:
            b.fail(f"{k}.watchdog.feedback_timeout", f"expected at least two cycles "
                   f"({2.0 / cfg.cycle_hz:g} s at {cfg.cycle_hz:g} Hz), got {ax.watchdog.feedback_timeout!r}")
        if ax.drive.command_timeout < 2.0 / cfg.cycle_hz:
            b.fail(f"{k}.drive.command_timeout", f"expected at least two cycles "
                   f"({2.0 / cfg.cycle_hz:g} s at {cfg.cycle_hz:g} Hz), got {ax.drive.command_timeout!r}")
        if not ax.motion.soft_min < ax.motion.soft_max:  # before every check that reads the limits as a range
            b.fail(f"{k}.motion.soft_max", f"expected more than soft_min {ax.motion.soft_min:g} rad, "
                   f"got {ax.motion.soft_max!r}")
        stops = ax.plant.end_stops
        if stops.min is not None and stops.max is not None and not stops.min < stops.max:
            b.fail(f"{k}.plant.end_stops.max", f"expected more than end_stops.min {stops.min:g} rad, got {stops.max!r}")
        if stops.min is not None and ax.motion.soft_min <= stops.min:
            b.fail(f"{k}.motion.soft_min", f"expected inside the end stop at {stops.min:g} rad, got {ax.motion.soft_min!r}")
        if stops.max is not None and ax.motion.soft_max >= stops.max:
            b.fail(f"{k}.motion.soft_max", f"expected inside the end stop at {stops.max:g} rad, got {ax.motion.soft_max!r}")
        if ax.cue.kind == "position" and ax.cue.sines:
            low, high = cue_extent(ax.cue)
            if low < ax.motion.soft_min or high > ax.motion.soft_max:
                b.fail(f"{k}.cue", f"the built-in cue can reach {low:+.3f} .. {high:+.3f} rad, outside the soft "
                       f"limits [{ax.motion.soft_min:g}, {ax.motion.soft_max:g}]: lower its amplitudes or offset")
        _check_controller(ax.controller, f"{k}.controller", b)
        adaptation = getattr(ax.controller, "adaptation", None)
        if adaptation is not None and adaptation.sensor == "load" and not ax.encoder.has_load_encoder:
            b.fail(f"{k}.controller.adaptation.sensor", "'load' needs a load encoder "
                   "(encoder.load_counts_per_rev > 0); use 'motor' or 'auto'")
        wants = controller_kind(ax.controller.type).loop
        if ax.cue.kind != wants:
            b.fail(f"{k}.cue.kind", f"controller {ax.controller.type!r} needs a {wants!r} cue, got {ax.cue.kind!r}")
        m = ax.motion
        if not m.soft_min <= m.park_position <= m.soft_max:
            b.fail(f"{k}.motion.park_position", f"expected within the soft limits [{m.soft_min:g}, {m.soft_max:g}] rad, "
                   f"got {m.park_position!r}")
        for i, step in enumerate(ax.load.steps):
            if step.end is not None and step.end < step.start:
                b.fail(f"{k}.load.steps[{i}].end", f"expected a time after start {step.start:g} s, got {step.end!r}")
    for name, c in cfg.controllers.items():
        _check_controller(c, f"controllers.{name}", b)
    if cfg.physics_hz < cfg.cycle_hz:
        b.fail("physics_hz", f"expected at least cycle_hz ({cfg.cycle_hz:g} Hz), got {cfg.physics_hz!r}")
    from gateway.mechanics.modes import MAX_RATE_STEP, fastest_mode

    for name, ax in cfg.axes.items():
        what, rate, keys = fastest_mode(ax.plant)
        if rate / cfg.physics_hz > MAX_RATE_STEP:
            b.fail("physics_hz", f"the emulator's step of 1/{cfg.physics_hz:g} s cannot follow {what} of axis {name} "
                   f"({rate:.4g} /s, axis.{name}.plant's {keys}): expected at least {rate / MAX_RATE_STEP:.4g} Hz "
                   f"(or that part of the plant softer, or its mass heavier), got {cfg.physics_hz!r}")


def _check_controller(c, key: str, b: _Builder) -> None:
    from gateway.control.registry import controller_kind

    check = controller_kind(c.type).check
    for sub, message in check(c) if check is not None else ():
        b.fail(f"{key}{sub}", message)


def parse_config(data: dict, source: str = "<config>") -> MachineConfig:
    """Build and validate a MachineConfig from an already parsed TOML document."""
    b = _Builder(source)
    data = dict(data)
    if "axes" in data:
        b.fail("axes", "unknown key: axes are written as [axis.NAME] tables")
    defaults = data.pop("axis_defaults", {})
    axes = data.pop("axis", None)
    if not isinstance(defaults, dict):
        b.fail("axis_defaults", f"expected a table, got {_describe(defaults)}")
    if axes is None:
        b.fail("axis", "missing; expected at least one [axis.NAME] table")
    if not isinstance(axes, dict):
        b.fail("axis", f"expected a table of [axis.NAME] tables, got {_describe(axes)}")
    library = data.get("controllers", {})
    if not isinstance(library, dict):
        b.fail("controllers", f"expected a table of [controllers.NAME] tables, got {_describe(library)}")
    # the machine's own keys and its [controllers.NAME] first: a bad value in a named controller is
    # reported at the table it is written in, not at the first axis that names it
    cfg = b.build(MachineConfig, data, "")
    merged = {}
    for name, table in axes.items():
        if not isinstance(table, dict):
            b.fail(f"axis.{name}", f"expected a table, got {_describe(table)}")
        table = _deep_merge(defaults, table)
        if "controller" in table:
            table["controller"] = _axis_controller(table["controller"], library, f"axis.{name}.controller", b)
        ax = b.build(AxisConfig, table, f"axis.{name}")
        if ax.model is None:  # the gateway believes the plant unless told otherwise
            ax = dataclasses.replace(ax, model=AxisModelConfig.of_plant(ax.plant))
        merged[name] = ax
    cfg = dataclasses.replace(cfg, axes=merged)
    _check_machine(cfg, b)
    return cfg


def _axis_controller(value: Any, library: dict, key: str, b: _Builder) -> Any:
    """An axis' controller: the name of a [controllers.NAME], an inline table, or an inline table
    with `base = "NAME"`, that controller with this table's keys laid over it (an axis whose own
    gearbox was measured keeps the shared tuning and carries its own play and model)."""
    ref, overrides = (value, {}) if isinstance(value, str) else (None, value)
    if isinstance(value, dict) and "base" in value:
        ref, overrides = value["base"], {k: v for k, v in value.items() if k != "base"}
        key += ".base"
        if not isinstance(ref, str):
            b.fail(key, f"expected the name of a [controllers.NAME] table, got {_describe(ref)}")
    if ref is None:
        return value
    if ref not in library:
        known = ", ".join(sorted(library)) or "none"
        b.fail(key, f"no [controllers.{ref}] table (named controllers: {known})")
    return _deep_merge(library[ref], overrides) if overrides else library[ref]


def load_config(path: str | Path) -> MachineConfig:
    """A machine file; one with `base = "PRESET"` (or a path, relative to the file) is that
    document with this one's keys laid over it, table by table."""
    return parse_config(_document(Path(path), []), str(path))


def _document(path: Path, chain: list[Path]) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(str(path), "", "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(str(path), "", f"cannot read it: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "", f"not valid TOML: {exc}") from None
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base:
        raise ConfigError(str(path), "base", f"expected a preset name or a file, got {_describe(base)}")
    candidate = path.parent / base
    base_path = candidate if base.endswith(".toml") and candidate.is_file() else preset_path(base)
    if not base_path.is_file():
        raise ConfigError(str(path), "base", f"no preset or file {base!r} (presets: {', '.join(preset_names())})")
    if base_path.resolve() in [p.resolve() for p in chain + [path]]:
        raise ConfigError(str(path), "base", f"{base!r} is based on this file again (a cycle)")
    return _overlay(_document(base_path, chain + [path]), data)


def _overlay(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        out[key] = _overlay(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def load_preset(name: str) -> MachineConfig:
    return load_config(preset_path(name))
