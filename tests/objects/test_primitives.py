"""Primitive generators: closed meshes in the object frame, exact mass properties, symmetry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mobigrasp.errors import InvalidMeshError, UnitsError, UnknownObjectError
from mobigrasp.objects import (
    THESIS_OBJECTS,
    box_symmetry,
    cuboid,
    cylinder,
    milk_carton,
    thesis_object,
)


def test_cuboid_mass_properties_match_the_formulas() -> None:
    x, y, z = 0.04, 0.07, 0.12
    m = cuboid(x, y, z, density=700.0)
    mesh = m.to_trimesh()
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    np.testing.assert_allclose(m.bounds, [[-x / 2, -y / 2, 0.0], [x / 2, y / 2, z]], atol=1e-15)
    mass = 700.0 * x * y * z
    assert m.physical.mass == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(m.physical.center_of_mass, [0, 0, z / 2], atol=1e-15)
    expected = mass / 12.0 * np.diag([y**2 + z**2, x**2 + z**2, x**2 + y**2])
    np.testing.assert_allclose(m.physical.inertia, expected, rtol=1e-9, atol=1e-15)
    assert m.physical.mass_source == "density"


def test_cylinder_volume_is_the_prism_volume_and_stands_on_z0() -> None:
    r, h, n = 0.03, 0.1, 64
    m = cylinder(r, h, mass=0.5, sections=n)
    mesh = m.to_trimesh()
    assert mesh.is_watertight
    polygon_area = 0.5 * n * r**2 * np.sin(2 * np.pi / n)
    assert mesh.volume == pytest.approx(polygon_area * h, rel=1e-9)
    assert m.bounds[0, 2] == pytest.approx(0.0, abs=1e-15)
    assert m.bounds[1, 2] == pytest.approx(h)
    assert m.physical.mass == 0.5 and m.physical.mass_source == "given"
    izz = 0.5 * 0.5 * r**2
    assert m.physical.inertia[2][2] == pytest.approx(izz, rel=0.01)
    assert m.symmetry.kind == "continuous"
    assert m.symmetry.axis == (0.0, 0.0, 1.0)
    assert m.symmetry.center == pytest.approx((0.0, 0.0, h / 2))


def test_carton_is_closed_and_has_the_thesis_dimensions() -> None:
    m = milk_carton()
    mesh = m.to_trimesh()
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    np.testing.assert_allclose(m.extents, [0.072, 0.097, 0.215], atol=1e-7)
    assert m.bounds[0, 2] == pytest.approx(0.0, abs=1e-7)
    body = 0.072 * 0.097 * (0.215 - 0.02 - 0.017)
    gable = 0.072 * 0.097 * 0.02 / 2
    assert body + gable < mesh.volume < body + gable + 0.072 * 0.004 * 0.017 + 2e-5
    # the cap sits on the +y roof slope and pulls the centre of mass that way
    assert m.physical.center_of_mass[1] > 0.0
    assert abs(m.physical.center_of_mass[0]) < 1e-9


def test_carton_symmetry_is_exact_except_for_the_cap() -> None:
    m = milk_carton(spacing=0.004)
    R = m.symmetry.rotation_set()
    assert len(R) == 2
    c = np.asarray(m.symmetry.center)
    turned = (m.points - c) @ R[1].T + c
    dist, _ = cKDTree(m.points).query(turned)
    off = dist > 0.006
    assert off.mean() < 0.05  # only the cap (and its mirror image) fail to match
    assert np.all(m.points[off, 2] > 0.215 - 0.02 - 0.017 - 1e-6)  # all of them on the roof


@pytest.mark.parametrize(
    ("extents", "order"), [((0.02, 0.03, 0.05), 4), ((0.06, 0.06, 0.16), 8), ((0.1,) * 3, 24)]
)
def test_box_symmetry_rotations_form_a_group_mapping_the_box_onto_itself(
    extents: tuple[float, float, float], order: int
) -> None:
    m = cuboid(*extents)
    sym = m.symmetry
    R = sym.rotation_set()
    assert sym.kind == "discrete" and len(R) == order
    np.testing.assert_allclose(R[0], np.eye(3))
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    c = np.asarray(sym.center)
    verts = np.asarray(m.vertices)
    for Ri in R:
        moved = (verts - c) @ Ri.T + c
        d, _ = cKDTree(verts).query(moved)
        assert d.max() < 1e-12
    # closure: every product is in the set
    prods = np.einsum("aij,bjk->abik", R, R).reshape(-1, 9)
    d, _ = cKDTree(R.reshape(-1, 9)).query(prods)
    assert d.max() < 1e-12
    assert box_symmetry(extents, c) == sym


def test_thesis_objects_have_their_documented_sizes_and_plausible_masses() -> None:
    assert set(THESIS_OBJECTS) == {"bottle", "box", "carton", "medicine_box"}
    expected = {
        "bottle": ((0.075, 0.075, 0.22), (0.7, 1.0)),
        "box": ((0.06, 0.06, 0.16), (0.15, 0.4)),
        "carton": ((0.072, 0.097, 0.215), (1.1, 1.6)),
        "medicine_box": ((0.10, 0.045, 0.03), (0.01, 0.08)),
    }
    for name, (ext, (lo, hi)) in expected.items():
        m = thesis_object(name, spacing=0.006)
        assert m.name == name
        np.testing.assert_allclose(m.extents, ext, atol=1e-7)
        assert lo < m.physical.mass < hi
        assert m.to_trimesh().is_watertight
    assert thesis_object("bottle", spacing=0.006).symmetry.kind == "continuous"
    assert len(thesis_object("box", spacing=0.006).symmetry.rotations) == 8
    assert len(thesis_object("medicine_box", spacing=0.006).symmetry.rotations) == 4


def test_bad_dimensions_are_refused() -> None:
    with pytest.raises(UnknownObjectError, match="bottle"):
        thesis_object("teapot")
    with pytest.raises(InvalidMeshError, match="positive"):
        cuboid(-0.1, 0.1, 0.1)
    with pytest.raises(InvalidMeshError, match="positive"):
        cylinder(float("nan"), 0.1)
    with pytest.raises(UnitsError, match="metres"):
        cuboid(60.0, 60.0, 160.0)
