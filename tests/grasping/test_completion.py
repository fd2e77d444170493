"""The mirror completion of a partial cloud (grasping/completion.py): a box seen obliquely gets
its hidden back face back, too-deep planes are refused by what the camera saw, no consistent
plane means no completion, and the completed box gets grasps the observed cloud alone cannot."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mobigrasp.errors import ConfigError, GraspError, MobigraspError
from mobigrasp.grasping import GraspConfig, PartialGraspConfig, search_partial, unseen_volume
from mobigrasp.grasping.completion import (
    CompletionError,
    DepthView,
    MirrorConfig,
    complete_mirror,
    inside_footprint,
    mirror_candidates,
    rendered_view,
    violation_shares,
)

PLANE = (np.array([0.0, 0.0, 1.0]), 0.0)
CAMERA = np.array([-1.1, 0.0, 0.65])  # about 30 deg above the table, 1.3 m from the box
HALF = np.array([0.05, 0.09, 0.015])  # a flat box 10 x 18 x 3 cm lying on z = 0
F, SIZE = 600.0, 200  # the pinhole [px] and the image's side [px]
SMALL = GraspConfig(num_samples=120, num_selected=40, num_closing=2)


def _pinhole(camera: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3, 3) rows: the optical frame's axes (x right, y down, z to ``target``)."""
    z = (target - camera) / np.linalg.norm(target - camera)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def _box_scene(yaw: float) -> tuple[DepthView, np.ndarray, np.ndarray]:
    """A ray-cast depth image of the box (turned ``yaw`` about z) on the table, and the cloud
    it measured with the hit faces' outward normals (the cloud's frame: the table's)."""
    R_cam = _pinhole(CAMERA, np.array([0.0, 0.0, HALF[2]]))
    c = (SIZE - 1) / 2.0
    u, v = np.meshgrid(np.arange(SIZE), np.arange(SIZE))
    rays = np.stack([(u - c) / F, (v - c) / F, np.ones((SIZE, SIZE))], -1).reshape(-1, 3)
    rays = rays @ R_cam  # the cloud's frame; unit optical z, so t is the depth
    cy, sy = np.cos(yaw), np.sin(yaw)
    R_box = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    o = R_box.T @ (CAMERA - [0.0, 0.0, HALF[2]])  # the box frame: centred, faces on the axes
    r = rays @ R_box
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-HALF - o) / r, (HALF - o) / r
    t_near = np.max(np.minimum(t1, t2), axis=1)
    t_far = np.min(np.maximum(t1, t2), axis=1)
    box = (t_near <= t_far) & (t_near > 0.0)
    t_table = -CAMERA[2] / rays[:, 2]
    depth = np.where(box, t_near, np.where(t_table > 0, t_table, np.nan))
    hit = o + t_near[box, None] * r[box]
    axis = np.argmax(np.abs(hit) / HALF, axis=1)
    n_box = np.zeros_like(hit)
    n_box[np.arange(len(hit)), axis] = np.sign(hit[np.arange(len(hit)), axis])
    points = CAMERA + t_near[box, None] * rays[box]
    view = DepthView(depth.reshape(SIZE, SIZE), F, F, c, c, R_cam, CAMERA)
    return view, points, n_box @ R_box.T


def _back_face(yaw: float, spacing: float = 0.003) -> np.ndarray:
    """Points of the face the camera cannot see: +x of the box (turned ``yaw``)."""
    a = np.arange(-HALF[1], HALF[1], spacing)
    b = np.arange(0.004, 2 * HALF[2], spacing)
    A, B = np.meshgrid(a, b)
    local = np.column_stack([np.full(A.size, HALF[0]), A.ravel(), B.ravel() - HALF[2]])
    cy, sy = np.cos(yaw), np.sin(yaw)
    R_box = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return local @ R_box.T + [0.0, 0.0, HALF[2]]


@pytest.mark.parametrize("yaw_deg", [0.0, 20.0])
def test_the_hidden_back_face_of_a_box_seen_obliquely_is_recovered(yaw_deg: float) -> None:
    yaw = np.radians(yaw_deg)
    view, P, N = _box_scene(yaw)
    back = _back_face(yaw)
    z, D = view.measured(back)
    assert np.mean(z > D - 1e-3) > 0.95  # hidden (but for the pixels along its top edge)
    # the defaults forgive the silhouettes 2 px (stereo edges are that far off): the plane
    # may lie up to a few mm deeper than the box's centre, the back face twice that
    default = complete_mirror(P, N, CAMERA, PLANE, view)
    assert default is not None and -0.003 < default.offset < 0.008
    # on this exact (ray-cast) view, with no silhouette forgiven, within a step of the centre
    c = complete_mirror(P, N, CAMERA, PLANE, view, MirrorConfig(window=0))
    assert c is not None
    assert abs(c.angle_deg - yaw_deg) <= 5.0 + 1e-9
    assert abs(c.offset) < 0.0045
    reach = cKDTree(c.points).query(back)[0]
    assert np.mean(reach < 0.006) > 0.9, np.percentile(reach, [50, 90])
    n_back = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    on_back = np.abs((c.points - [0, 0, HALF[2]]) @ n_back - HALF[0]) < 0.006
    assert np.mean(c.normals[on_back] @ n_back > np.cos(np.radians(10.0))) > 0.9
    # nothing mirrored lies where the camera saw the table
    z, D = view.measured(c.points)
    assert not np.any(np.isfinite(D) & (z < D - MirrorConfig().margin))


def test_too_deep_planes_are_refused_by_what_the_camera_saw() -> None:
    view, P, N = _box_scene(0.0)
    cfg = MirrorConfig(angles_deg=(0.0,), window=0, offset_step=0.005)
    M, _, offsets, _ = mirror_candidates(P, CAMERA, PLANE, cfg)
    share = violation_shares(P, M, offsets, view, cfg.margin)[0]
    s = offsets[0]  # every 5 mm from the front face x = -5 cm: one of them is x = 0
    true = np.abs(s) < 0.001  # the box's own symmetry plane
    assert true.sum() == 1 and np.all(share[true] <= cfg.max_violation)
    deep = s > 0.008  # a back face 1.6 cm or more behind the true one: the top would show
    assert np.all(share[deep] > cfg.max_violation), share[deep]
    shallow = s < -0.02  # the top's back half mirrored in front of the box, seen as table
    assert np.all(share[shallow] > cfg.max_violation)
    # the same holds in a view rendered from the cloud and the plane alone
    rendered = rendered_view(P, CAMERA, PLANE)
    c = complete_mirror(P, N, CAMERA, PLANE, rendered, MirrorConfig(angles_deg=(0.0,)))
    assert c is not None and -0.003 < c.offset < 0.008


def test_no_plane_consistent_means_no_completion_and_the_old_search() -> None:
    view, P, N = _box_scene(0.0)
    # a view that saw nothing but a far wall: every mirrored point would have been seen
    wall = DepthView(
        np.full((SIZE, SIZE), 10.0), F, F, view.cx, view.cy, view.R_camera_cloud, CAMERA
    )
    assert complete_mirror(P, N, CAMERA, PLANE, wall) is None
    cfg = PartialGraspConfig(search=SMALL, normal_radius=0.006)
    with pytest.raises(GraspError, match="no mirror plane was consistent"):
        search_partial(P, PLANE, normals=N, camera_origin=CAMERA, config=cfg, view=wall)


def test_completion_none_keeps_the_observed_search_and_all_of_the_unseen_volume() -> None:
    view, P, N = _box_scene(0.0)
    cfg = PartialGraspConfig(search=SMALL, normal_radius=0.006, completion="none")
    # from one side: no two opposite faces seen, so no grasp, as before the completion
    with pytest.raises(GraspError, match=r"not completed\)"):
        search_partial(P, PLANE, normals=N, camera_origin=CAMERA, config=cfg, view=view)
    # a cylinder seen from above the side gets grasps; the unseen volume is every point's ray
    a = np.arange(0.0, 2 * np.pi, 0.003 / 0.035)
    z = np.arange(0.0015, 0.11, 0.003)
    A, Z = np.meshgrid(a, z)
    Pc = np.column_stack([0.035 * np.cos(A.ravel()), 0.035 * np.sin(A.ravel()), Z.ravel()])
    Nc = np.column_stack([np.cos(A.ravel()), np.sin(A.ravel()), np.zeros(A.size)])
    seen = np.sum(Nc * (CAMERA - Pc), axis=1) > 0.0
    found = search_partial(Pc[seen], PLANE, normals=Nc[seen], camera_origin=CAMERA, config=cfg)
    assert found.completion is None and found.counts["completed"] == 0
    expected = unseen_volume(found.points, CAMERA, PLANE, depth=cfg.unseen_depth)
    np.testing.assert_array_equal(found.unseen, expected)


def test_the_completed_box_gets_grasps_between_an_observed_and_a_mirrored_face() -> None:
    view, P, N = _box_scene(0.0)
    cfg = PartialGraspConfig(search=SMALL, normal_radius=0.006)
    found = search_partial(P, PLANE, normals=N, camera_origin=CAMERA, config=cfg, seed=0, view=view)
    c = found.completion
    assert c is not None and len(found.grasps) > 0
    g = found.grasps
    # closing along x, between the seen front face (x = -5 cm) and the mirrored back one
    across = np.abs(g.closing[:, 0])
    between = across > np.cos(np.radians(25.0))
    assert between.any()
    # never narrower than the box; wider by what the plane's depth allows
    held = g.widths[between] * across[between]
    assert np.all((held > 2 * HALF[0] - 0.006) & (held < 2 * HALF[0] + 0.025)), held
    # the unseen volume is kept over the completed footprint only: none of the table's
    # shadow behind the box remains
    assert len(found.unseen) > 0 and np.all(found.unseen[:, 0] <= c.points[:, 0].max())
    assert np.all(found.unseen[:, 0] < HALF[0] + 0.02)
    full = unseen_volume(found.points, CAMERA, PLANE, depth=cfg.unseen_depth)
    assert np.any(full[:, 0] > HALF[0] + 0.02)
    # the same seed gives the same grasps
    again = search_partial(P, PLANE, normals=N, camera_origin=CAMERA, config=cfg, seed=0, view=view)
    np.testing.assert_array_equal(g.poses, again.grasps.poses)


def test_the_footprint_keeps_samples_over_the_hull_only() -> None:
    square = np.array([[0, 0, 0.01], [0.1, 0, 0.01], [0.1, 0.1, 0.01], [0, 0.1, 0.01]])
    samples = np.array([[0.05, 0.05, 0.0], [0.2, 0.05, 0.0], [0.098, 0.05, 0.0]])
    np.testing.assert_array_equal(inside_footprint(samples, square, PLANE, 0.0), [1, 0, 1])
    np.testing.assert_array_equal(inside_footprint(samples, square, PLANE, 0.003), [1, 0, 0])
    line = np.array([[0, 0, 0.01], [0.1, 0, 0.01]])
    assert inside_footprint(samples, line, PLANE, 0.0).all()  # degenerate: nothing dropped


def test_bad_settings_and_views_raise_clear_errors() -> None:
    with pytest.raises(ConfigError, match="angles_deg"):
        MirrorConfig(angles_deg=(95.0,))
    with pytest.raises(ConfigError, match="completion"):
        PartialGraspConfig(completion="magic")  # type: ignore[arg-type]
    with pytest.raises(CompletionError, match=r"\(H, W\)"):
        DepthView(np.zeros(5), 1.0, 1.0, 0.0, 0.0)
    with pytest.raises(CompletionError, match="rotation"):
        DepthView(np.zeros((4, 4)), 1.0, 1.0, 0.0, 0.0, np.ones((3, 3)))
    with pytest.raises(CompletionError, match="intrinsics"):
        DepthView(np.zeros((4, 4)), -1.0, 1.0, 0.0, 0.0)
    with pytest.raises(CompletionError, match="points and normals"):
        view, P, N = _box_scene(0.0)
        complete_mirror(P[:2], N[:2], CAMERA, PLANE, view)
    assert issubclass(CompletionError, MobigraspError)
