"""`lashgate config schema`: the reference covers every key the presets use, from the schema itself."""

from __future__ import annotations

import json
import tomllib

from click.testing import CliRunner

from gateway.cli import main
from gateway.config.reference import reference
from gateway.resources import preset_names, preset_path


def _keys(table: dict, path: str = ""):
    for k, v in table.items():
        here = f"{path}.{k}" if path else k
        if isinstance(v, dict):
            yield from _keys(v, here)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                yield from _keys(item, here)
        else:
            yield here


def _generic(key: str) -> str:
    parts = key.split(".")
    if parts[0] in ("axis", "controllers") and len(parts) > 2:
        parts = ["axis", "NAME"] + (["controller"] if parts[0] == "controllers" else []) + parts[2:]
    elif parts[0] == "axis_defaults":
        parts = ["axis", "NAME"] + parts[1:]
    return ".".join(parts)


def test_every_key_of_every_preset_is_in_the_reference():
    documented = set()
    for k in reference():
        section = k.section.split(" with ")[0].strip("[]")
        documented.add(f"{section}.{k.name}" if section else k.name)
    for name in preset_names():
        data = tomllib.loads(preset_path(name).read_text())
        for key in _keys(data):
            generic = _generic(key)
            if generic == "axis.NAME.controller":  # a named controller: a string
                continue
            assert generic in documented, f"{name}: {key} ({generic}) is not in the reference"


def test_schema_command_prints_units_and_bounds_and_json():
    r = CliRunner().invoke(main, ["config", "schema", "watchdog"])
    assert r.exit_code == 0, r.output
    assert "feedback_timeout" in r.output and "unit s" in r.output and "> 0" in r.output
    r = CliRunner().invoke(main, ["config", "schema", "--json"])
    keys = json.loads(r.output)
    assert any(k["name"] == "backlash" and k["unit"] == "rad" for k in keys)
    assert CliRunner().invoke(main, ["config", "schema", "no-such-section"]).exit_code == 2
    # a section as a machine file writes it, without the axis name's placeholder
    r = CliRunner().invoke(main, ["config", "schema", "axis.plant.shaft"])
    assert r.exit_code == 0 and "[axis.NAME.plant.shaft]" in r.output and "backlash" in r.output, r.output


def test_the_reference_gives_the_largest_magnitude_the_loader_takes_where_a_key_sets_no_lower_bound():
    keys = {(k.section, k.name): k for k in reference()}
    drive = "[axis.NAME.drive]"
    assert keys[drive, "gear_ratio"].bounds == "> 0, <= 1e+09"
    assert keys["[axis.NAME.encoder]", "motor_counts_per_rev"].bounds == ">= 4, <= 4294967296"
    assert keys["", "cycle_hz"].bounds == "> 0, <= 4000"  # its own bound is lower
    unbounded = [k for k in keys.values() if k.kind == "number" and "magnitude <= 1e+09" in k.bounds]
    assert unbounded, "a number with no lower bound shows the magnitude it may have"
