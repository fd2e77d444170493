"""Small DORA scenes shared by the simulation tests."""

from __future__ import annotations

import pytest

from mobigrasp.sim import CameraConfig, SceneConfig, SimWorld


@pytest.fixture()
def robot_world():
    """DORA alone (no objects), camera at VGA."""
    with SimWorld(SceneConfig(objects=(), camera=CameraConfig(mode="672x376"))) as w:
        yield w
