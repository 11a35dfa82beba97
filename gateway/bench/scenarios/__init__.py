"""Bench scenarios; importing this package registers them all."""

from gateway.bench.scenarios import (  # noqa: F401
    ensica,
    friction_axis,
    identify,
    motion_library,
    soft_switching_map,
    spring_balance,
    tue_models,
    tue_sine,
    tue_soft_switching,
    tue_torque_observer,
)
