"""Fixtures of the perception tests: real frames, candidate models, synthetic depth renders."""

from __future__ import annotations

from pathlib import Path

import pytest

from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import RGBDFrame, load_frame

YCB = ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "006_mustard_bottle")
THESIS = ("bottle", "box", "carton", "medicine_box")


def _import_ycb(shared: Path, name: str) -> ObjectModel:
    from mobigrasp.objects.mesh_io import import_mesh

    return import_mesh(shared / "ycb" / "meshes" / f"{name}_textured.gltf")


@pytest.fixture(scope="session")
def candidates(shared_data: Path) -> list[ObjectModel]:
    """The 4 YCB objects and the thesis' primitives."""
    from mobigrasp.objects.primitives import thesis_object

    return [_import_ycb(shared_data, n) for n in YCB] + [thesis_object(n) for n in THESIS]


@pytest.fixture(scope="session")
def cracker(candidates: list[ObjectModel]) -> ObjectModel:
    return candidates[0]


@pytest.fixture(scope="session")
def cheezit(shared_data: Path) -> RGBDFrame:
    return load_frame(shared_data / "real_rgbd" / "cheezit")


@pytest.fixture(scope="session")
def blue_mug(shared_data: Path) -> RGBDFrame:
    return load_frame(shared_data / "real_rgbd" / "blue_mug")
