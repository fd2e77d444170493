"""Fixtures of the pipeline tests: a small object library built once per session."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def pipeline_library(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A library holding the bottle and the medicine box with their RG6 grasps."""
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline import ensure_objects

    root = tmp_path_factory.mktemp("library")
    ensure_objects(ObjectLibrary(root), ["bottle", "medicine_box"], progress=None)
    return root
