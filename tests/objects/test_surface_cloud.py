"""Surface clouds: points on the surface, outward normals, blue-noise spacing, seeds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from mobigrasp.errors import ConfigError
from mobigrasp.objects import cuboid_mesh, cylinder_mesh, poisson_disk, sample_surface


def _box_face_residual(p: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """Distance of points to the nearest face plane of a box standing on z = 0."""
    c = p - [0.0, 0.0, ext[2] / 2]
    return np.min(np.abs(np.abs(c) - ext / 2), axis=1)


@pytest.mark.parametrize("method", ["poisson", "uniform"])
def test_points_lie_on_the_box_with_its_outward_face_normals(method: str) -> None:
    ext = np.array([0.05, 0.08, 0.12])
    pts, nrm = sample_surface(cuboid_mesh(*ext), spacing=0.004, method=method, seed=3)
    assert len(pts) > 500
    assert _box_face_residual(pts, ext).max() < 1e-12
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-12)
    c = pts - [0.0, 0.0, ext[2] / 2]
    axis = np.argmax(np.abs(c) / ext, axis=1)  # which face a point is on
    expected = np.zeros_like(nrm)
    expected[np.arange(len(c)), axis] = np.sign(c[np.arange(len(c)), axis])
    np.testing.assert_allclose(nrm, expected, atol=1e-9)


def test_poisson_spacing_holds_and_covers_the_surface() -> None:
    mesh = cylinder_mesh(0.03, 0.1)
    spacing = 0.004
    pts, nrm = sample_surface(mesh, spacing=spacing, seed=0)
    d, _ = cKDTree(pts).query(pts, k=2)
    assert d[:, 1].min() >= spacing  # blue noise: no two points closer than the spacing
    probe, _ = sample_surface(mesh, spacing=spacing, method="uniform", count=3000, seed=99)
    gap, _ = cKDTree(pts).query(probe)
    assert gap.max() < 2.0 * spacing  # and no hole much larger than it
    side = np.abs(pts[:, 2] - 0.05) < 0.049
    radial = pts[side, :2] / np.linalg.norm(pts[side, :2], axis=1, keepdims=True)
    assert np.all(np.sum(nrm[side, :2] * radial, axis=1) > 0.99)


def test_uniform_sampling_is_area_weighted() -> None:
    ext = np.array([0.2, 0.02, 0.01])  # faces of very different area
    pts, _ = sample_surface(cuboid_mesh(*ext), method="uniform", count=40_000, seed=1)
    c = pts - [0.0, 0.0, ext[2] / 2]
    axis = np.argmax(np.abs(c) / ext, axis=1)
    areas = 2 * np.array([ext[1] * ext[2], ext[0] * ext[2], ext[0] * ext[1]])
    share = np.bincount(axis, minlength=3) / len(pts)
    np.testing.assert_allclose(share, areas / areas.sum(), atol=0.01)


def test_sampling_is_seeded() -> None:
    mesh = cuboid_mesh(0.05, 0.05, 0.05)
    a = sample_surface(mesh, spacing=0.005, seed=7)
    b = sample_surface(mesh, spacing=0.005, seed=7)
    c = sample_surface(mesh, spacing=0.005, seed=8)
    np.testing.assert_array_equal(a[0], b[0])
    assert len(a[0]) != len(c[0]) or not np.array_equal(a[0], c[0])


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 400), radius=st.floats(0.02, 0.3))
def test_poisson_disk_is_a_maximal_independent_set(seed: int, n: int, radius: float) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.random((n, 3))
    keep = poisson_disk(pts, radius, np.random.default_rng(seed))
    kept = pts[keep]
    if len(kept) > 1:
        d, _ = cKDTree(kept).query(kept, k=2)
        assert d[:, 1].min() >= radius
    rest = np.setdiff1d(np.arange(n), keep)
    if len(rest):
        d, _ = cKDTree(kept).query(pts[rest])
        assert d.max() < radius  # every dropped point has a kept neighbour: maximal


def test_bad_spacing_is_refused() -> None:
    mesh = cuboid_mesh(0.05, 0.05, 0.05)
    with pytest.raises(ConfigError, match="positive"):
        sample_surface(mesh, spacing=0.0)
    with pytest.raises(ConfigError, match="larger spacing"):
        sample_surface(mesh, spacing=1e-5)
    with pytest.raises(ConfigError, match="poisson or uniform"):
        sample_surface(mesh, method="grid")  # type: ignore[arg-type]
