"""Surface clouds with outward normals, sampled from a triangle mesh.

Two samplers, both seeded and vectorised:

- ``uniform``: area-weighted random faces, uniform barycentric coordinates (``count`` points, or
  the number a ``spacing`` implies);
- ``poisson``: blue noise. An area-weighted uniform over-sample (8 candidates per final point)
  is thinned to a maximal set with no two points closer than ``spacing``: every conflicting
  pair within ``spacing`` is found with a KD-tree, then a random-priority maximal independent
  set is taken in parallel rounds (Luby's algorithm: a candidate joins when it has the lowest
  priority among its undecided neighbours; its neighbours leave). About log(N) numpy rounds,
  no loop over points.

Each point takes the normal of the face it was drawn from. Face normals are outward when the
mesh was oriented by :func:`mobigrasp.objects.repair.orient_outward` (primitives are closed and
outward by construction).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import ConfigError, InvalidMeshError

__all__ = ["SURFACE_VERSION", "expected_count", "poisson_disk", "sample_surface"]

SURFACE_VERSION = "surface-1"
_OVERSAMPLE = 8
# maximal Poisson-disk sets of radius r cover a plane at about 0.6 / r^2 points per area
_MIS_DENSITY = 0.6


def expected_count(area: float, spacing: float) -> int:
    """About how many Poisson-disk points of ``spacing`` [m] cover ``area`` [m^2]."""
    return max(1, round(_MIS_DENSITY * area / spacing**2))


def sample_surface(
    mesh: Any,
    *,
    spacing: float = 0.003,
    method: Literal["poisson", "uniform"] = "poisson",
    count: int | None = None,
    seed: int = 0,
    max_points: int = 200_000,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points on ``mesh`` and their outward unit normals.

    Args:
        mesh: a ``trimesh.Trimesh`` whose face normals point outward.
        spacing: [m] minimum distance between points (``poisson``), or the spacing whose
            Poisson-disk count sets the number of points (``uniform`` without ``count``).
        count: number of points for ``uniform``.
        max_points: refuse spacings that would give more final points than this.

    Returns:
        points (N, 3) float64 [m] and normals (N, 3) float64, both in the mesh frame.
    """
    if not (np.isfinite(spacing) and spacing > 0):
        raise ConfigError(f"surface spacing must be a positive number of metres, got {spacing!r}")
    if method not in ("poisson", "uniform"):
        raise ConfigError(f"unknown sampling method {method!r}; choose poisson or uniform")
    area = float(mesh.area)
    if not area > 0:
        raise InvalidMeshError("mesh has zero surface area; nothing to sample")
    rng = np.random.default_rng(seed)
    n_final = expected_count(area, spacing) if count is None else int(count)
    if n_final > max_points:
        raise ConfigError(
            f"spacing {spacing} m gives about {n_final} points on {area:.4f} m^2 "
            f"(limit {max_points}); choose a larger spacing"
        )
    if method == "uniform":
        return _uniform(mesh, max(1, n_final), rng)
    pts, nrm = _uniform(mesh, max(16, _OVERSAMPLE * n_final), rng)
    keep = poisson_disk(pts, spacing, rng)
    return pts[keep], nrm[keep]


def _uniform(
    mesh: Any, n: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``n`` area-weighted uniform samples and the normals of their faces."""
    areas = np.asarray(mesh.area_faces, dtype=float)
    cdf = np.cumsum(areas)
    face = np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right")
    face = np.minimum(face, len(areas) - 1)
    tri = np.asarray(mesh.triangles, dtype=float)[face]
    u, v = rng.random((2, n))
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    pts = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    nrm = np.asarray(mesh.face_normals, dtype=float)[face]
    return pts, nrm


def poisson_disk(
    points: NDArray[np.float64], radius: float, rng: np.random.Generator
) -> NDArray[np.int64]:
    """Indices of a maximal subset of ``points`` (N, 3) with pairwise distances >= ``radius``.

    Random-priority maximal independent set of the graph joining points closer than
    ``radius`` (Luby's parallel rounds).
    """
    from scipy.spatial import cKDTree

    n = len(points)
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n)
    a = np.concatenate([pairs[:, 0], pairs[:, 1]])
    b = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(a, kind="stable")
    a, b = a[order], b[order]  # sorted by a: each node's neighbour list is contiguous
    prio = rng.permutation(n).astype(np.int64)
    state = np.zeros(n, dtype=np.int8)  # 0 undecided, 1 kept, -1 removed
    while len(a):
        starts = np.flatnonzero(np.r_[True, a[1:] != a[:-1]])
        best = np.full(n, n, dtype=np.int64)  # lowest priority among undecided neighbours
        best[a[starts]] = np.minimum.reduceat(prio[b], starts)
        win = (state == 0) & (prio < best)
        state[win] = 1
        state[b[win[a]]] = -1  # neighbours of a winner leave
        live = (state[a] == 0) & (state[b] == 0)
        a, b = a[live], b[live]  # only edges between undecided points matter from now on
    state[state == 0] = 1  # points left without undecided neighbours are kept
    return np.flatnonzero(state == 1)
