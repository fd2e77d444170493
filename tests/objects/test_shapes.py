"""The procedural object families: closed meshes, sizes from the seed, the user's path."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.errors import UnknownObjectError
from mobigrasp.objects import ObjectLibrary
from mobigrasp.objects.shapes import SHAPE_FAMILIES, shape_mesh, shape_object


@pytest.mark.parametrize("family", sorted(SHAPE_FAMILIES))
def test_every_family_is_a_closed_mesh_on_the_floor(family: str) -> None:
    for seed in (0, 1, 7):
        mesh, mass = shape_mesh(family, seed)
        assert mesh.is_watertight and mesh.volume > 0 and mass > 0
        lo, hi = mesh.bounds
        assert lo[2] == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-9)
        assert 0.01 < hi[2] < 0.3 and np.all(hi - lo < 0.3)


def test_the_seed_draws_the_dimensions() -> None:
    a, _ = shape_mesh("flat_box", 0)
    b, _ = shape_mesh("flat_box", 0)
    c, _ = shape_mesh("flat_box", 1)
    np.testing.assert_array_equal(a.extents, b.extents)
    assert not np.allclose(a.extents, c.extents)
    # a flat box lies flat, the thin tool is at most 2 cm tall
    assert a.extents[2] <= 0.035 and shape_mesh("thin_tool", 3)[0].extents[2] <= 0.02


def test_shape_objects_arrive_as_a_users_mesh(tmp_path) -> None:
    model = shape_object("puck", 2)
    assert model.name == "puck_s2" and model.kind == "mesh" and model.symmetry.kind == "none"
    lib = ObjectLibrary(tmp_path)
    lib.add(model)
    assert lib.load("puck_s2").physical.mass == pytest.approx(shape_mesh("puck", 2)[1])


def test_an_unknown_family_names_the_known_ones() -> None:
    with pytest.raises(UnknownObjectError, match="flat_box"):
        shape_mesh("teapot")
