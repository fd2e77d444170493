"""Hand boxes, the table rules, cloud and capsule checks; SAT against brute-force sampling."""

from __future__ import annotations

import numpy as np
from planning_scene import Q_READY, TABLE_TOP, grasp_frame

from mobigrasp.planning import Box, Scene, check_configurations, check_hand_poses, hand_boxes
from mobigrasp.planning.collision import _boxes_overlap_box
from mobigrasp.planning.kinematics import _inv


def _side_grasp(centre) -> np.ndarray:
    return grasp_frame(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.asarray(centre))


def _inside(points, c, R, h) -> np.ndarray:
    local = (points - c) @ R
    return np.all(np.abs(local) <= h + 1e-12, axis=-1)


def test_hand_boxes_leave_the_closing_region_free(model) -> None:
    w = 0.07
    G = _side_grasp([0.8, 0.0, 1.0])
    c, R, h = hand_boxes(model, G, w)
    g = model.gripper
    # points between the pads (the object) are in no box; points in the fingers are
    between = G[:3, 3] + np.outer(np.linspace(-w / 2 + 1e-3, w / 2 - 1e-3, 9), G[:3, 1])
    for b in range(3):
        assert not _inside(between, c[0, b], R[0, b], h[0, b]).any()
    finger = G[:3, 3] + (w / 2 + g.finger_thickness / 2) * G[:3, 1]
    assert _inside(finger, c[0, 0], R[0, 0], h[0, 0])
    # the palm box ends at the flange: tcp_depth(w) behind the grasp centre
    flange = G[:3, 3] - float(g.tcp_depth(w)) * G[:3, 0]
    back = c[0, 2] - h[0, 2, 0] * R[0, 2][:, 0]
    np.testing.assert_allclose(back, flange, atol=1e-12)
    # fingertips reach pad_length / 2 beyond the grasp centre
    tip = c[0, 0] + h[0, 0, 0] * R[0, 0][:, 0]
    np.testing.assert_allclose((tip - G[:3, 3]) @ G[:3, 0], g.pad_length / 2, atol=1e-12)


def test_sat_agrees_with_sampling() -> None:
    rng = np.random.default_rng(5)
    table = Box.table((0.0, 0.0), (0.6, 0.4), 0.7, yaw=0.3, frame="base")
    grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 9)] * 3, indexing="ij"), -1).reshape(-1, 3)
    agree = 0
    for _ in range(300):
        from scipy.spatial.transform import Rotation

        R = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
        h = rng.uniform(0.02, 0.15, 3)
        c = rng.uniform([-0.6, -0.5, 0.4], [0.6, 0.5, 1.0])
        hit = bool(_boxes_overlap_box(c[None], R[None], h[None], table, 0.0)[0])
        pts = c + (grid * h) @ R.T
        sampled = bool(np.any(table.distance(pts) == 0.0))
        if sampled:
            assert hit  # sampling found overlap: SAT must too
        agree += hit == sampled
    assert agree > 250  # they differ only for thin overlaps the grid misses


def test_hand_over_table_rules(model, table) -> None:
    scene = Scene(table=table)
    top = table.top_z
    ok, why = check_hand_poses(model, _side_grasp([0.8, 0.0, top + 0.05]), 0.06, scene)
    assert ok[0], why
    ok, why = check_hand_poses(model, _side_grasp([0.8, 0.0, top + 0.01]), 0.06, scene)
    assert not ok[0] and "below the table top" in why[0]
    # beside the table, below its top, clear of it: allowed
    ok, why = check_hand_poses(model, _side_grasp([0.8, 1.0, top - 0.2]), 0.06, scene)
    assert ok[0], why
    # poking into the table's side from beside it
    G = grasp_frame(
        np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.9, 0.62, top - 0.1])
    )
    ok, why = check_hand_poses(model, G, 0.06, scene)
    assert not ok[0] and "table" in why[0]


def test_cloud_points_in_the_fingers_are_collisions(model, table) -> None:
    G = _side_grasp([0.8, 0.0, TABLE_TOP + 0.1])
    w = 0.06
    finger = G[:3, 3] + (w / 2 + 0.006) * G[:3, 1]
    between = G[:3, 3]
    ok, why = check_hand_poses(model, G, w, Scene(table=table, obstacles=[finger]))
    assert not ok[0] and "finger" in why[0]
    ok, _ = check_hand_poses(model, G, w, Scene(table=table, obstacles=[between]))
    assert ok[0]
    palm = G[:3, 3] - 0.15 * G[:3, 0]
    ok, why = check_hand_poses(model, G, w, Scene(table=table, obstacles=[palm]))
    assert not ok[0] and "gripper body" in why[0]


def test_arm_capsules_against_table_and_cloud(model) -> None:
    q = Q_READY
    ok, why = check_configurations(model, q, 0.1, Scene())
    assert ok[0], why
    # a table around the upper arm
    P = model.link_points(q)
    elbow = P[2]
    high = Box.table(elbow[:2], (0.3, 0.3), elbow[2] + 0.02, frame="base")
    ok, why = check_configurations(model, q, 0.1, Scene(table=high))
    assert not ok[0] and "table" in why[0]
    mid_forearm = (P[2] + P[3]) / 2
    ok, why = check_configurations(model, q, 0.1, Scene(obstacles=[mid_forearm]))
    assert not ok[0] and "arm would hit another object" in why[0]
    ok, _ = check_configurations(
        model, q, 0.1, Scene(obstacles=[mid_forearm + np.array([0, 0, 0.3])])
    )
    assert ok[0]


def test_scene_moves_between_frames(table) -> None:
    T = np.eye(4)
    T[:3, 3] = [0.3, -0.2, 0.0]
    moved = Scene(table=table, obstacles=[[1.0, 0.0, 0.8]]).moved(T, "world")
    back = moved.moved(_inv(T), "base")
    np.testing.assert_allclose(back.table.T_frame_box, table.T_frame_box, atol=1e-12)
    np.testing.assert_allclose(back.obstacles, [[1.0, 0.0, 0.8]], atol=1e-12)
