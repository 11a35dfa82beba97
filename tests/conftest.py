"""Shared test helpers: configs built from the shipped presets, lock-step machines."""

from __future__ import annotations

import dataclasses
import os

import pytest
from hypothesis import settings

# CI draws the same examples every run (a red CI is then a real regression, never a new draw);
# local runs keep exploring new random examples.
settings.register_profile("ci", derandomize=True, deadline=None)
if os.environ.get("CI"):
    settings.load_profile("ci")

from gateway.config import load_preset


@pytest.fixture
def default_cfg():
    return load_preset("motion-base-3dof")


@pytest.fixture
def tue_cfg():
    return load_preset("tue-dct-2006")


def replace_axis(cfg, name, **changes):
    ax = dataclasses.replace(cfg.axes[name], **changes)
    return dataclasses.replace(cfg, axes={**cfg.axes, name: ax})

