"""Fixtures for the planning tests: DORA's planning model and a table in its base frame."""

from __future__ import annotations

import pytest
from planning_scene import TABLE_TOP

from mobigrasp.planning import Box, Scene, dora_planning_model


@pytest.fixture(scope="session")
def model():
    return dora_planning_model()


@pytest.fixture()
def table() -> Box:
    return Box.table((1.05, 0.0), (0.8, 1.2), TABLE_TOP, frame="base")


@pytest.fixture()
def scene(table: Box) -> Scene:
    return Scene(table=table)
