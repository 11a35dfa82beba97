"""numba's njit where it is installed, else the functions run as the Python they are written in.

The emulator's mechanics are plain functions on floats and arrays (the crank's weight and springs
shared with the gateway's model of them, gateway.mechanics, which never imports numba); compiled,
a sub-step costs ~0.03 µs."""

from __future__ import annotations

try:
    from numba import njit
except ImportError:  # pragma: no cover - exercised where numba has no wheel
    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

__all__ = ["njit"]
