"""Shared fixtures: the data made by others in ../shared/data, temporary libraries, seeds."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

REPO = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path:
    """The shared data folder: $MOBIGRASP_SHARED/data or <repo>/../shared/data."""
    root = Path(os.environ.get("MOBIGRASP_SHARED", REPO.parent / "shared"))
    return root / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = shared_data_dir()
    if not path.is_dir():
        pytest.fail(f"shared data not found at {path}; set MOBIGRASP_SHARED to the shared/ folder")
    return path
