"""lashgate gateway: CAN drive gateway with per-axis backlash compensation."""

__version__ = "0.1.0"
