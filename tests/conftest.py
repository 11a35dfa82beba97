"""Shared test helpers: configs built from the shipped presets, lock-step machines."""

from __future__ import annotations

import dataclasses

import pytest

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

