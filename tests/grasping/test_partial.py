"""Grasps on partial clouds (grasping/partial.py): between observed opposite faces, never
through the volume the camera could not see, within the RG6's stroke, seeded, clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.errors import MobigraspError
from mobigrasp.grasping import (
    GraspConfig,
    PartialCloudError,
    PartialGraspConfig,
    TooFewPointsError,
    partial_grasps,
    rg6,
    search_partial,
    unseen_volume,
)
from mobigrasp.grasping.hand_boxes import hand_boxes

PLANE = (np.array([0.0, 0.0, 1.0]), 0.0)  # the support z = 0, the camera above it
SMALL = PartialGraspConfig(search=GraspConfig(num_samples=120, num_selected=40, num_closing=2))


def _frustum(half_bottom: float, half_top: float, height: float, spacing: float) -> np.ndarray:
    """Points on the top and the four sides of a square frustum standing on z = 0."""
    pts = []
    n = int(2 * half_bottom / spacing) + 1
    for z in np.arange(spacing / 2, height, spacing):
        h = half_bottom + (half_top - half_bottom) * z / height
        s = np.linspace(-h, h, n)
        for sign in (1.0, -1.0):
            pts.append(np.column_stack([np.full(n, sign * h), s, np.full(n, z)]))  # x faces
            pts.append(np.column_stack([s, np.full(n, sign * h), np.full(n, z)]))  # y faces
    g = np.linspace(-half_top, half_top, int(2 * half_top / spacing) + 1)
    X, Y = np.meshgrid(g, g)
    pts.append(np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, height)]))
    return np.concatenate(pts)


def test_grasps_on_a_frustum_seen_from_above_close_between_its_observed_opposite_faces() -> None:
    # the sides lean 8 deg inwards: a camera above sees all four and the top
    hb, height = 0.03, 0.07
    ht = hb - height * np.tan(np.radians(8.0))
    P = _frustum(hb, ht, height, 0.003)
    # a noise-free cloud: normals from a 6 mm neighbourhood (the default 15 mm, sized for
    # stereo noise, blends them across the edges, and a corner-to-corner closing can pass)
    cfg = PartialGraspConfig(search=SMALL.search, normal_radius=0.006)
    found = search_partial(P, PLANE, camera_origin=(0.0, 0.0, 1.0), config=cfg, seed=0)
    g = found.grasps
    assert len(g) > 5 and g.frame == "camera"
    closing = g.closing
    # across the faces: closing within the friction cone of the x or the y axis, horizontal
    across = np.maximum(np.abs(closing[:, 0]), np.abs(closing[:, 1]))
    assert np.all(across > np.cos(np.radians(27.0)))
    # the width between the pads is the frustum's at the grasp's height (the voxel cloud
    # lies up to a few mm inside the surface)
    z = g.centers[:, 2]
    expected = 2 * (hb + (ht - hb) * z / height)
    tilt = 1.0 / across
    assert np.all(np.abs(g.widths - expected * tilt) < 0.012)
    assert np.all(np.abs(g.centers[:, :2]) < hb)
    assert np.all((g.quality >= 0.0) & (g.quality <= 1.0))


def _cylinder_view(
    camera: np.ndarray, r: float, h: float, spacing: float
) -> tuple[np.ndarray, np.ndarray]:
    """The surface points of a vertical cylinder (axis through the origin, on z = 0) that face
    ``camera`` (what it sees of a convex object), with their outward normals."""
    a = np.arange(0.0, 2 * np.pi, spacing / r)
    z = np.arange(spacing / 2, h, spacing)
    A, Z = np.meshgrid(a, z)
    side = np.column_stack([r * np.cos(A.ravel()), r * np.sin(A.ravel()), Z.ravel()])
    side_n = np.column_stack([np.cos(A.ravel()), np.sin(A.ravel()), np.zeros(A.size)])
    g = np.arange(-r, r, spacing)
    X, Y = np.meshgrid(g, g)
    inside = X.ravel() ** 2 + Y.ravel() ** 2 <= r * r
    top = np.column_stack([X.ravel()[inside], Y.ravel()[inside], np.full(inside.sum(), h)])
    top_n = np.tile([0.0, 0.0, 1.0], (len(top), 1))
    P, N = np.vstack([side, top]), np.vstack([side_n, top_n])
    seen = np.sum(N * (camera - P), axis=1) > 0.0
    return P[seen], N[seen]


def _occluded(camera: np.ndarray, q: np.ndarray, r: float, h: float) -> np.ndarray:
    """(K,) whether the camera's line of sight to each of ``q`` (K, 3) passes through the solid
    cylinder (or ``q`` is inside it): the volume the camera cannot see."""
    u = np.linspace(0.0, 1.0, 400)[None, :, None]
    s = camera + u * (q[:, None, :] - camera)  # (K, U, 3) along each line of sight
    inside = (s[..., 0] ** 2 + s[..., 1] ** 2 <= r * r) & (s[..., 2] >= 0.0) & (s[..., 2] <= h)
    return inside.any(axis=1)


def _finger_samples(poses: np.ndarray, widths: np.ndarray, shrink: float) -> np.ndarray:
    """(N, S, 3) points filling each grasp's two finger boxes, opened to width + 2 cm (where
    the pipeline's approach ends), shrunk by ``shrink`` on every side."""
    g = rg6()
    c, R, half = hand_boxes(g, poses, np.clip(widths + 0.02, 0.0, g.max_width))
    grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    out = []
    for k in (0, 1):
        loc = grid[None] * np.maximum(half[:, k] - shrink, 0.0)[:, None, :]
        out.append(np.einsum("nij,nsj->nsi", R[:, k], loc) + c[:, k][:, None, :])
    return np.concatenate(out, axis=1)


def test_no_finger_enters_the_volume_behind_the_seen_surface_without_the_check_some_do() -> None:
    camera = np.array([0.9, -0.6, 0.55])  # about 30 deg above the table, 1.1 m away
    r, h = 0.035, 0.11
    P, N = _cylinder_view(camera, r, h, 0.003)
    # the rule without a shape prior: all the camera could not see is occupied
    alone = PartialGraspConfig(search=SMALL.search, completion="none")
    found = search_partial(P, PLANE, normals=N, camera_origin=camera, config=alone, seed=1)
    assert len(found.grasps) > 0 and len(found.unseen) > 100
    # the samples are hidden (but for a few behind the voxel-averaged silhouette's points)
    assert np.mean(_occluded(camera, found.unseen, r, h)) > 0.95
    samples = _finger_samples(found.grasps.poses, found.grasps.widths, shrink=0.003)
    hidden = _occluded(camera, samples.reshape(-1, 3), r, h).reshape(samples.shape[:2])
    assert not hidden.any(), f"{int(hidden.any(axis=1).sum())} grasps reach into unseen space"
    # the same search with the unseen volume switched off sends fingers behind the can
    blind = PartialGraspConfig(search=SMALL.search, unseen_depth=0.0, completion="none")
    loose = search_partial(P, PLANE, normals=N, camera_origin=camera, config=blind, seed=1)
    s2 = _finger_samples(loose.grasps.poses, loose.grasps.widths, shrink=0.003)
    assert _occluded(camera, s2.reshape(-1, 3), r, h).reshape(s2.shape[:2]).any()


def _in_cylinder(q: np.ndarray, r: float, h: float) -> np.ndarray:
    return (q[..., 0] ** 2 + q[..., 1] ** 2 <= r * r) & (q[..., 2] >= 0.0) & (q[..., 2] <= h)


def test_with_the_mirror_completion_fingers_reach_behind_the_can_but_never_into_it() -> None:
    camera = np.array([0.9, -0.6, 0.55])
    r, h = 0.035, 0.11
    P, N = _cylinder_view(camera, r, h, 0.003)
    found = search_partial(P, PLANE, normals=N, camera_origin=camera, config=SMALL, seed=1)
    c = found.completion
    assert c is not None and len(found.grasps) > 0
    # the mirror plane passes near the axis, so the mirrored half lies on the hidden side
    assert abs(c.offset - float(c.normal @ np.zeros(3))) < 0.01
    # (the deepest consistent plane: a few mm deep, never inside the can)
    radial = np.hypot(c.points[:, 0], c.points[:, 1]) - r
    assert np.mean((radial > -0.003) & (radial < 0.012)) > 0.9
    samples = _finger_samples(found.grasps.poses, found.grasps.widths, shrink=0.003)
    assert not _in_cylinder(samples, r, h).any()
    # the unseen volume is kept over the completed can only, not in its shadow on the table
    assert np.all(np.hypot(found.unseen[:, 0], found.unseen[:, 1]) < r + 0.01)


def test_widths_fit_the_rg6_stroke_and_the_hand_stays_above_the_plane() -> None:
    camera = np.array([0.9, -0.6, 0.55])
    P, N = _cylinder_view(camera, 0.035, 0.11, 0.003)
    cfg = SMALL.search
    g = partial_grasps(P, PLANE, normals=N, camera_origin=camera, config=SMALL, seed=2)
    grip = rg6()
    assert np.all(g.widths >= cfg.min_object_width)
    assert np.all(g.widths + cfg.clearance <= grip.max_width + 1e-9)
    w_open = np.clip(g.widths + cfg.clearance, 0.0, grip.max_width)
    closed = grip.closed_frames(g.poses, w_open, g.widths)  # the fingertips move forward
    for G, w in ((g.poses, w_open), (closed, g.widths)):
        c, R, half = hand_boxes(grip, G, w)
        lowest = c[..., 2] - np.sum(np.abs(R[..., 2, :]) * half, axis=-1)
        assert np.all(lowest >= cfg.table_clearance - 1e-9)


def test_the_same_seed_gives_the_same_grasps() -> None:
    camera = np.array([0.9, -0.6, 0.55])
    P, N = _cylinder_view(camera, 0.035, 0.11, 0.003)
    a = partial_grasps(P, PLANE, normals=N, camera_origin=camera, config=SMALL, seed=3)
    b = partial_grasps(P, PLANE, normals=N, camera_origin=camera, config=SMALL, seed=3)
    c = partial_grasps(P, PLANE, normals=N, camera_origin=camera, config=SMALL, seed=4)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.quality, b.quality)
    assert a.poses.shape != c.poses.shape or not np.array_equal(a.poses, c.poses)


def test_unseen_samples_lie_behind_their_points_and_above_the_plane() -> None:
    camera = np.array([0.0, 0.0, 1.0])
    P = np.array([[0.0, 0.0, 0.10], [0.2, 0.0, 0.05]])
    U = unseen_volume(P, camera, PLANE, depth=0.5, step=0.005)
    assert len(U) > 10 and np.all(U[:, 2] >= -1e-9)
    # each sample is on the ray of a point, farther from the camera than it
    d = U - camera
    ok = np.zeros(len(U), dtype=bool)
    for p in P:
        ray = (p - camera) / np.linalg.norm(p - camera)
        along = d @ ray
        off = np.linalg.norm(d - along[:, None] * ray, axis=1)
        ok |= (off < 1e-6) & (along > np.linalg.norm(p - camera))
    assert ok.all()
    short = unseen_volume(P, camera, PLANE, depth=0.02, step=0.005)
    assert len(short) == 2 * 4  # 4 samples of 5 mm within 2 cm behind each point


@pytest.mark.parametrize(
    ("points", "kwargs", "error", "words"),
    [
        (np.zeros((10, 2)), {}, PartialCloudError, "(N, 3)"),
        (np.full((50, 3), np.nan), {}, PartialCloudError, "non-finite"),
        (np.column_stack([np.zeros((8, 2)), np.full(8, 0.05)]), {}, TooFewPointsError, "at least"),
        (np.full((50, 3), 0.05), {"camera_origin": (0.0, 0.0, -1.0)}, PartialCloudError, "above"),
        (np.full((50, 3), 0.05), {"camera_origin": (0.0, 1.0)}, PartialCloudError, "(3,)"),
        (np.full((50, 3), 0.05), {"normals": np.zeros((3, 3))}, PartialCloudError, "normals"),
    ],
)
def test_bad_input_raises_a_clear_error(points, kwargs, error, words) -> None:
    args = {"camera_origin": (0.0, 0.0, 1.0), **kwargs}
    with pytest.raises(error) as e:
        partial_grasps(points, PLANE, **args)
    assert isinstance(e.value, MobigraspError) and words in str(e.value)


def test_a_bad_plane_is_refused() -> None:
    with pytest.raises(PartialCloudError, match="normal"):
        partial_grasps(np.full((50, 3), 0.05), (np.zeros(3), 0.0), camera_origin=(0, 0, 1.0))
