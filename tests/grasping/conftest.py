"""Fixtures of the grasping tests: primitive object models (see grasp_models.py)."""

from __future__ import annotations

import pytest
from grasp_models import box_model, cylinder_model

from mobigrasp.objects.model import ObjectModel


@pytest.fixture(scope="session")
def cylinder() -> ObjectModel:
    return cylinder_model(0.03, 0.12)


@pytest.fixture(scope="session")
def box() -> ObjectModel:
    return box_model((0.05, 0.08, 0.20))
