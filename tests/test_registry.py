"""The controller registry: built-ins in one place each, and a plug-in through an entry point."""

from __future__ import annotations

import sys
import textwrap

import pytest

from gateway.config import ConfigError, load_preset, parse_config
from gateway.control import controller_kinds
from gateway.control.registry import ENTRY_POINT_GROUP
from tests.harness import Machine

PLUGIN = '''
from dataclasses import dataclass
from typing import Literal

from gateway.config.schema import q
from gateway.control.pid import PidPosition
from gateway.config import PidConfig
from gateway.control.registry import ControllerKind


@dataclass(frozen=True, kw_only=True)
class HalfPidConfig:
    """A PID whose output is scaled (a law from outside lashgate)."""

    type: Literal["half_pid"] = "half_pid"
    scale: float = q("1", "output scale", default=0.5, gt=0.0, le=1.0)
    kp: float = q("N·m/rad", "proportional gain", required=True, ge=0.0)


class HalfPid:
    def __init__(self, c):
        self.scale = c.scale
        self.pid = PidPosition(PidConfig(kp=c.kp))
        self.steps = 0

    def reset(self, torque=0.0):
        self.pid.reset(torque)

    def step(self, reference, feedback, dt):
        self.steps += 1
        return self.scale * self.pid.step(reference, feedback, dt)


KIND = ControllerKind("half_pid", HalfPidConfig, lambda c, ctx: HalfPid(c), "position", "a scaled PID")
BROKEN = "not a kind"
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """An installed distribution `halfpid` declaring entry points in the controllers group."""
    def install(target: str):
        (tmp_path / "halfpid_plugin.py").write_text(PLUGIN)
        info = tmp_path / "halfpid-0.1.dist-info"
        info.mkdir(exist_ok=True)
        (info / "METADATA").write_text("Metadata-Version: 2.1\nName: halfpid\nVersion: 0.1\n")
        (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\nhalf_pid = halfpid_plugin:{target}\n")
        monkeypatch.syspath_prepend(str(tmp_path))
        controller_kinds.cache_clear()
    yield install
    controller_kinds.cache_clear()
    sys.modules.pop("halfpid_plugin", None)


def _with_controller(table: str) -> dict:
    import tomllib
    from gateway.resources import preset_path

    data = tomllib.loads(preset_path("motion-base-3dof").read_text())
    data["axis_defaults"]["controller"] = tomllib.loads(textwrap.dedent(table))
    return data


def test_every_builtin_controller_is_registered_with_its_loop():
    kinds = controller_kinds()
    assert {"pid", "pi_speed", "pi_observer", "speed_filter", "soft_switching", "fuzzy_inverse",
            "torque_inverse", "linuxcnc"} <= set(kinds)
    assert kinds["soft_switching"].loop == "speed" and kinds["torque_inverse"].loop == "position"


def test_a_plugin_controller_loads_from_the_config_and_drives_the_axes(plugin):
    plugin("KIND")
    cfg = parse_config(_with_controller('type = "half_pid"\nkp = 22640.0\nscale = 0.8\n'), "plugin.toml")
    assert cfg.axes["front"].controller.type == "half_pid"
    assert cfg.axes["front"].controller.scale == 0.8
    m = Machine(cfg)
    m.gateway.enable(0.0)
    m.run(1.0)
    front = m.gateway.axes["front"]
    assert front.controller.steps > 100
    assert front.state.value == "enabled"
    with pytest.raises(ConfigError, match="scale: expected a value <= 1"):
        parse_config(_with_controller('type = "half_pid"\nkp = 1.0\nscale = 3.0\n'), "plugin.toml")


def test_a_broken_plugin_is_a_config_error_naming_the_entry_point(plugin):
    plugin("BROKEN")
    with pytest.raises(ConfigError, match="entry point 'half_pid'.*expected a gateway.control.registry.ControllerKind"):
        load_preset("motion-base-3dof")


def test_an_unknown_controller_type_lists_the_known_ones():
    with pytest.raises(ConfigError, match=r"controller.type: expected one of 'pid'"):
        parse_config(_with_controller('type = "nope"\n'), "x.toml")
