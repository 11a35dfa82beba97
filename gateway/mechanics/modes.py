"""The fastest motions of a two-mass plant: what a fixed-step integration of it must resolve.

The emulator steps its plant by semi-implicit Euler (emulator.physics), stable for a linear mode
of rate r while r·h < 2 and accurate to a per cent or so of its period only well below that. Each
linear part of the plant is such a mode: the shaft's spring and damper between both masses, the
end stops' on the load, each viscous friction on its mass.
"""

from __future__ import annotations

import math

from gateway.config.schema import PlantConfig

MAX_RATE_STEP = 0.5  # rate · step: a mode's period spans at least 4π ≈ 12.6 steps


def plant_modes(plant: PlantConfig) -> list[tuple[str, float, str]]:
    """(what, rate in rad/s or 1/s, the plant's keys it comes from) of each linear part."""
    jm, jl = plant.motor_inertia, plant.load_inertia
    both = 1.0 / jm + 1.0 / jl
    modes = [("the shaft's resonance", math.sqrt(plant.shaft.stiffness * both), "shaft.stiffness and the inertias"),
             ("the shaft's damping", plant.shaft.damping * both, "shaft.damping and the inertias"),
             ("the motor's viscous friction", plant.motor_viscous / jm, "motor_viscous / motor_inertia"),
             ("the load's viscous friction", plant.load_viscous / jl, "load_viscous / load_inertia")]
    stops = plant.end_stops
    if stops.min is not None or stops.max is not None:
        modes += [("the end stops' stiffness", math.sqrt(stops.stiffness / jl), "end_stops.stiffness / load_inertia"),
                  ("the end stops' damping", stops.damping / jl, "end_stops.damping / load_inertia")]
    return modes


def fastest_mode(plant: PlantConfig) -> tuple[str, float, str]:
    return max(plant_modes(plant), key=lambda m: m[1])
