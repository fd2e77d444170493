"""generate_grasps on primitives with known answers, checked against the dense model cloud."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from grasp_models import box_model, model_from_mesh

from mobigrasp.errors import GraspError
from mobigrasp.grasping import (
    GraspConfig,
    evaluate_hands,
    generate_grasps,
    gpd_hand,
    grasp_distances,
    rg6,
    working_cloud,
)
from mobigrasp.grasping.generate import sweep_clear
from mobigrasp.grasping.gripper import ParallelJawGripper

CFG = GraspConfig()
CONE = math.atan(CFG.friction)


def hand_boxes(points, pose, width, gripper: ParallelJawGripper, clearance: float, margin: float):
    """Counts of model points in the finger boxes, the palm box and the pad region of one grasp,
    every box shrunk by ``margin`` (an independent, per-grasp re-implementation), and of points
    between the fingers behind the pads wider than the width plus the contact tolerance."""
    q = (points - pose[:3, 3]) @ pose[:3, :3]
    x, y, z = q.T
    opening = width + clearance
    d = float(gripper.finger_depth(opening))
    half_pad, half_h = gripper.pad_length / 2, gripper.finger_height / 2
    px, py, pz = gripper.palm_size
    m = margin
    in_z = np.abs(z) <= half_h - m
    finger = (
        in_z
        & (x >= -d + m)
        & (x <= half_pad - m)
        & (np.abs(y) >= opening / 2 + m)
        & (np.abs(y) <= opening / 2 + gripper.finger_thickness - m)
    )
    palm = (
        (np.abs(z) <= pz / 2 - m) & (x <= -d - m) & (x >= -d - px + m) & (np.abs(y) <= py / 2 - m)
    )
    pads = (np.abs(z) <= half_h) & (np.abs(x) <= half_pad) & (np.abs(y) <= width / 2 + 0.003)
    behind = (
        (np.abs(z) <= half_h - m)
        & (x >= -d + m)
        & (x < -half_pad - m)
        & (np.abs(y) > width / 2 + CFG.contact_tolerance + m)
        & (np.abs(y) < opening / 2)
    )
    return int(finger.sum()), int(palm.sum()), int(pads.sum()), int(behind.sum())


def assert_collision_free(model, grasps, gripper, cfg=CFG) -> None:
    for T, w in zip(grasps.poses, grasps.widths):
        f, p, pads, behind = hand_boxes(model.points, T, w, gripper, cfg.clearance, margin=0.002)
        assert f == 0 and p == 0, f"hand collides: {f} finger, {p} palm points at width {w:.3f}"
        assert behind == 0, f"the fingers touch {behind} points behind the pads first"
        assert pads >= cfg.min_points


def test_cylinder_grasps_close_radially_or_axially(cylinder) -> None:
    """Radial across the diameter, axial across the height, or rim to rim across the diagonal
    (the pads on the two circular edges: an edge contact takes the pad's normal)."""
    g = generate_grasps(cylinder, rg6(), seed=0)
    assert len(g) == CFG.num_selected
    r, h = 0.03, 0.12
    closing_z = np.abs(g.closing[:, 2])
    tilt = np.arcsin(np.clip(closing_z, 0, 1))  # angle out of the horizontal plane
    radial = tilt <= CONE + 0.05
    axial = closing_z >= math.cos(CONE + 0.05)
    diagonal = math.atan2(h, 2 * r)
    rim = (np.abs(tilt - diagonal) <= CONE) & (np.abs(g.widths - math.hypot(2 * r, h)) < 0.006)
    assert np.all(radial | axial | rim)
    assert radial.sum() > 0.5 * len(g)
    assert rim.sum() < 0.1 * len(g)
    if rim.any():
        assert np.all(np.linalg.norm(g.centers[rim] - [0, 0, h / 2], axis=1) < 0.01)
    # radial: a chord through the axis, tilted at most by the cone: 2r <= w <= 2r / cos(tilt)
    wr, tr = g.widths[radial], tilt[radial]
    assert np.all(wr >= 2 * r - 0.004) and np.all(wr <= 2 * r / np.cos(tr) + 0.004)
    # the closing line passes near the axis: the widest chord lies within the pads, which reach
    # pad_length / 2 = 10 mm along the approach and finger_height / 2 = 15 mm along the hand axis
    c = g.centers[radial]
    y = g.closing[radial]
    yh = y[:, :2] / np.linalg.norm(y[:, :2], axis=1, keepdims=True)
    off = np.abs(c[:, 0] * yh[:, 1] - c[:, 1] * yh[:, 0])  # closing line to axis distance
    assert np.all(off < 0.015 + 0.004)
    assert np.median(off) < 0.005
    if axial.any():
        wa = g.widths[axial]
        assert np.all(np.abs(wa - h) < 0.02)
    assert np.all((g.quality > 0) & (g.quality <= 1))
    assert_collision_free(cylinder, g, rg6())


def test_box_grasps_close_across_faces_that_fit(box) -> None:
    gripper = rg6()
    g = generate_grasps(box, gripper, seed=1)
    ext = np.array([0.05, 0.08, 0.20])
    assert len(g) >= 100
    for y, w in zip(g.closing, g.widths):
        k = int(np.argmax(np.abs(y)))
        angle = math.acos(min(1.0, abs(y[k])))
        assert angle <= CONE + 1e-6, "closing outside the friction cone of the face normal"
        assert ext[k] + CFG.clearance <= gripper.max_width, "closing across a face too wide"
        assert ext[k] - 0.004 <= w <= ext[k] / math.cos(angle) + 0.004
    axes = np.argmax(np.abs(g.closing), axis=1)
    assert set(axes) == {0, 1}  # both narrow dimensions, never the 0.20 m height
    assert_collision_free(box, g, gripper)


def test_kept_grasps_are_antipodal_on_the_cloud(cylinder) -> None:
    """The normals of the points each pad touches lie in the friction cone of the closing."""
    g = generate_grasps(cylinder, rg6(), seed=3)
    gr = rg6()
    for T, w in zip(g.poses, g.widths):
        q = (cylinder.points - T[:3, 3]) @ T[:3, :3]
        n = cylinder.normals @ T[:3, :3]
        pad = (np.abs(q[:, 0]) <= gr.pad_length / 2) & (np.abs(q[:, 2]) <= gr.finger_height / 2)
        left = pad & (q[:, 1] <= -w / 2 + 0.002)
        right = pad & (q[:, 1] >= w / 2 - 0.002)
        assert left.any() and right.any()
        for side, sign in ((left, -1.0), (right, 1.0)):
            mean = n[side].mean(axis=0)
            cos = sign * mean[1] / np.linalg.norm(mean)
            assert cos >= math.cos(CONE) - 0.03


def test_nms_leaves_no_close_pair(box) -> None:
    g = generate_grasps(box, rg6(), seed=2)
    for i in range(len(g)):
        dt, dr = grasp_distances(g.poses[i], g.poses[i + 1 :])
        assert not np.any((dt < CFG.nms_translation) & (dr < CFG.nms_rotation))


def test_same_seed_same_grasps_other_seed_others(cylinder) -> None:
    cfg = GraspConfig(num_samples=60)
    a = generate_grasps(cylinder, rg6(), cfg, seed=5)
    b = generate_grasps(cylinder, rg6(), cfg, seed=5)
    c = generate_grasps(cylinder, rg6(), cfg, seed=6)
    for name, arr in a.to_arrays().items():
        np.testing.assert_array_equal(arr, b.to_arrays()[name])
    assert a.poses.shape != c.poses.shape or not np.array_equal(a.poses, c.poses)


def test_poses_are_rigid_and_widths_in_stroke(box) -> None:
    g = generate_grasps(box, gpd_hand(), GraspConfig(num_samples=80), seed=0)
    R = g.poses[:, :3, :3]
    np.testing.assert_allclose(
        R.transpose(0, 2, 1) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-9
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    assert np.all(g.widths + CFG.clearance <= gpd_hand().max_width + 1e-9)
    assert g.gripper == "gpd" and g.frame == "object"
    assert np.all(np.diff(g.quality) <= 0)  # best first


def test_cube_wider_than_the_stroke_is_refused() -> None:
    cube = box_model((0.3, 0.3, 0.3), name="big_cube", spacing=0.006)
    with pytest.raises(GraspError, match=r"0\.3\d m wide .*wider than the rg6 stroke 0\.16 m"):
        generate_grasps(cube, rg6(), GraspConfig(num_samples=40), seed=0)


def test_rg6_depth_follows_the_opening() -> None:
    """A 0.12 m wide slab is held with the palm at finger_depth(0.13) = 52 mm behind the pads,
    not the closed RG6's 80 mm: top-down grasps go no deeper than that, and a rigid hand with
    the 80 mm depth picks deeper grasps that the RG6's palm would hit. The RG6's links, which
    pivot 34 mm off the hand's axis, inside the slab's width, and swing down as it closes,
    stop them sooner: 1 cm below the top (the links clear its edges by a few millimetres)."""
    height = 0.06
    slab = box_model((0.12, 0.04, height), name="slab")
    gripper = rg6()
    cfg = GraspConfig(num_samples=150)
    g = generate_grasps(slab, gripper, cfg, seed=0)
    wide = g.subset(np.flatnonzero(g.widths > 0.11))
    assert len(wide) >= 5
    assert_collision_free(slab, wide, gripper)
    for T, w in zip(wide.poses, wide.widths):  # the pads sit on the slab, touching both sides
        q = (slab.points - T[:3, 3]) @ T[:3, :3]
        pad = (np.abs(q[:, 0]) <= 0.01) & (np.abs(q[:, 2]) <= 0.015)
        assert q[pad, 1].min() < -w / 2 + 0.003 and q[pad, 1].max() > w / 2 - 0.003
    top = wide.approaches[:, 2] < -0.99
    assert top.any()
    depth_below_top = height - wide.centers[top, 2]
    palm = float(gripper.finger_depth(0.12 + cfg.clearance))
    assert 0.04 < palm < 0.055
    assert np.all(depth_below_top <= palm + 0.002)
    assert depth_below_top.max() >= cfg.depth_step - 0.002
    P, _ = working_cloud(slab, gripper, cfg)
    assert np.all(sweep_clear(P, wide.poses, wide.widths, gripper, cfg))
    deeper = wide.poses[top].copy()  # a centimetre deeper, the links meet the slab's edges
    deeper[:, :3, 3] += 0.01 * deeper[:, :3, 0]
    assert not np.any(sweep_clear(P, deeper, wide.widths[top], gripper, cfg))

    rigid = replace(gripper, link_length=0.0, fixed_depth=float(gripper.finger_depth(0.0)))
    # (quality alone: with the table under it, the deepest ones reach below the slab's base)
    gr = generate_grasps(slab, rigid, replace(cfg, rest_grasps=0), seed=0)
    gr = gr.subset(np.flatnonzero(gr.widths > 0.11))
    hits = [
        hand_boxes(slab.points, T, w, gripper, cfg.clearance, margin=0.002)[1]
        for T, w in zip(gr.poses, gr.widths)
    ]
    assert max(hits) > 0


def test_sparse_cloud_is_densified_from_the_mesh_or_refused(box) -> None:
    gripper = rg6()
    rng = np.random.default_rng(0)
    pick = rng.choice(len(box.points), 300, replace=False)  # ~25 mm apart on this box
    sparse = replace(box, points=box.points[pick], normals=box.normals[pick])
    P, N = working_cloud(sparse, gripper, CFG)
    assert len(P) > 5 * 300  # filled in from the mesh
    outward = np.sum(N * (P - [0.0, 0.0, 0.10]), axis=1)
    assert np.mean(outward > 0) > 0.99  # normals stay outward
    g = generate_grasps(sparse, gripper, GraspConfig(num_samples=80), seed=0)
    assert_collision_free(box, g, gripper)
    no_mesh = replace(sparse, faces=np.zeros((0, 3), dtype=np.int64))
    with pytest.raises(GraspError, match="too sparse"):
        generate_grasps(no_mesh, gripper, seed=0)


def test_object_wider_behind_the_pads_is_not_held_by_the_pads() -> None:
    """An inverted cone (wider towards the top) and a wide 40 mm clearance: with the pads low on
    the cone, the fingers would touch the wider part behind the pads first, inside the opening;
    such hands are refused and only hands with the pads on the widest part are kept."""
    import trimesh

    angles = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    pts = np.vstack([ring * [0.02, 0.02, 0], ring * [0.045, 0.045, 0] + [0, 0, 0.1]])
    cone = model_from_mesh(trimesh.convex.convex_hull(pts), "inverted_cone")
    cfg = GraspConfig(num_samples=120, clearance=0.04)
    g = generate_grasps(cone, rg6(), cfg, seed=0)
    assert len(g) > 20
    assert_collision_free(cone, g, rg6(), cfg)
    top_down = g.approaches[:, 2] < -0.9
    assert top_down.any()
    assert np.all(g.centers[top_down, 2] > 0.1 - 0.03)


def test_quality_drops_as_the_closing_tilts_off_the_surface_normals(cylinder) -> None:
    """Across a cylinder through its axis the closing meets the normals head-on: quality near 1.
    Tilted out of the horizontal plane by 5 and 10 deg, the pads touch higher on one side and
    lower on the other; that is still inside the 26.6 deg cone, so the hand passes, but fewer
    perturbed closings (with less friction) hold. A centred top-down box grasp scores near 1."""

    def score(model, origin, R, depth):
        P, N = working_cloud(model, rg6(), CFG)
        rng = np.random.default_rng(0)
        ev = evaluate_hands(P, N, np.array([origin]), R[None], np.array([depth]), rg6(), CFG, rng)
        assert ev.valid[0, 0]
        return ev.quality[0, 0]

    side = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # approach, closing, axis
    q = []
    for deg in (0.0, 5.0, 10.0):
        a = math.radians(deg)
        about_x = np.array(
            [[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]]
        )
        q.append(score(cylinder, [0.03, 0, 0.06], side @ about_x, 0.03))
    assert q[0] > 0.95
    assert q[0] > q[1] > q[2]
    assert q[2] < q[0] - 0.3

    block = box_model((0.05, 0.08, 0.10), name="block")
    down = np.column_stack([[0, 0, -1.0], [1.0, 0, 0], [0, -1.0, 0]])
    assert score(block, [0, 0, 0.10], down, 0.03) > 0.9
