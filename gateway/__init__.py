"""lashgate: CAN drive gateway with per-axis backlash compensation.

The embedding entry points (documented in the README, section "Embedding"):

- configuration: `load_config(path)`, `load_preset(name)`, `parse_config(dict)` give a validated
  `MachineConfig` (SI units, referred to the gearbox output);
- cores, sans-I/O (frames and times in, frames out): `GatewayCore(cfg, references)` (the axes and
  their controllers; `MotionCue(cfg)` is the built-in reference source), `SupervisedGateway(cfg)`
  (the same under the machine supervisor: park, arm, follow, e-stop), `EmulatorCore(cfg)` (the
  drives and mechanics);
- runners: `LockStep` runs cores in simulated time (`LinkModel` sets its latency, jitter and loss);
  `RealTimeRunner(core, bus, period)` runs one on a python-can bus;
- controllers: `ControllerKind` and `controller_kinds()` (the registry; plug-ins use the
  `lashgate.controllers` entry-point group).

Names are imported on first use, so `import gateway` stays cheap.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "load_config": "gateway.config", "load_preset": "gateway.config", "parse_config": "gateway.config",
    "ConfigError": "gateway.config", "MachineConfig": "gateway.config",
    "GatewayCore": "gateway.core", "SupervisedGateway": "gateway.machine", "MotionCue": "gateway.motion",
    "EmulatorCore": "emulator.core",
    "LockStep": "gateway.runners.lockstep", "LinkModel": "gateway.runners.lockstep",
    "RealTimeRunner": "gateway.runners.realtime", "CoreFailure": "gateway.runners.realtime",
    "ControllerKind": "gateway.control.registry", "controller_kinds": "gateway.control.registry",
}

__all__ = sorted(_EXPORTS) + ["__version__"]

if TYPE_CHECKING:  # pragma: no cover
    from emulator.core import EmulatorCore
    from gateway.config import ConfigError, MachineConfig, load_config, load_preset, parse_config
    from gateway.control.registry import ControllerKind, controller_kinds
    from gateway.core import GatewayCore
    from gateway.machine import SupervisedGateway
    from gateway.motion import MotionCue
    from gateway.runners.lockstep import LinkModel, LockStep
    from gateway.runners.realtime import CoreFailure, RealTimeRunner


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'gateway' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value
