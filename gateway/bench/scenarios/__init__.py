"""Bench scenarios; importing this package registers them all."""

from gateway.bench.scenarios import tue_models  # noqa: F401
