"""Machine and axis configuration: typed, validated objects loaded once from TOML."""

from gateway.config.loader import ConfigError, load_config, load_preset, parse_config
from gateway.config.schema import (
    AxisConfig,
    AxisModelConfig,
    BusConfig,
    CueConfig,
    DriveConfig,
    EncoderConfig,
    GravityConfig,
    LimitsConfig,
    LoadConfig,
    MachineConfig,
    PidConfig,
    PiSpeedConfig,
    PlantConfig,
    ShaftConfig,
    SineComponent,
    TorqueSine,
    TorqueStep,
    WatchdogConfig,
)
from gateway.config.schema import ControllerConfig

__all__ = [
    "ConfigError", "load_config", "load_preset", "parse_config", "AxisConfig", "AxisModelConfig", "BusConfig",
    "CueConfig", "DriveConfig", "EncoderConfig", "GravityConfig", "LimitsConfig", "LoadConfig",
    "MachineConfig", "PidConfig", "PiSpeedConfig", "PlantConfig", "ShaftConfig", "SineComponent",
    "TorqueSine", "TorqueStep", "WatchdogConfig", "ControllerConfig",
]
