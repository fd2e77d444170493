"""Grasps for objects that lie low: a table under a flat box or a 2 cm tool leaves room only
for grasps from above, and the kept set must hold them for every likely resting pose."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.grasping import GraspConfig, generate_grasps, get_gripper
from mobigrasp.grasping.generate import usable_at_rest
from mobigrasp.objects import cuboid
from mobigrasp.objects.shapes import shape_object

#: the generator as it was: quality alone picks the kept grasps, no straight-down hands
QUALITY_ONLY = GraspConfig(rest_grasps=0, shallow_depth=0.0, rest_seeds=0, min_object_width=0.0)


def _upright(model) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = -float(np.min(model.vertices[:, 2]))
    return T[None]


@pytest.fixture(scope="module")
def rg6():
    return get_gripper("rg6")


@pytest.fixture(scope="module")
def tool():
    return shape_object("thin_tool")  # 19 mm tall, lying flat as modelled


def test_a_2cm_tool_lying_flat_gets_grasps_from_above(rg6, tool) -> None:
    cfg = GraspConfig()
    grasps = generate_grasps(tool, rg6, cfg, seed=0)
    usable = usable_at_rest(grasps.poses, grasps.widths, rg6, _upright(tool), cfg)[:, 0]
    down = grasps.approaches[:, 2] < -0.95
    assert np.sum(usable & down) >= 5
    # the fingertips of those stay above the table, the centre inside the tool's height
    assert np.all(grasps.centers[usable, 2] < tool.vertices[:, 2].max())
    old = generate_grasps(tool, rg6, QUALITY_ONLY, seed=0)
    assert np.sum(usable_at_rest(old.poses, old.widths, rg6, _upright(tool), cfg)) <= 2
    # sorted by quality, as every grasp set is
    assert np.all(np.diff(grasps.quality) <= 1e-12)


def test_every_likely_resting_pose_of_a_flat_box_keeps_its_share(rg6) -> None:
    box = cuboid(0.18, 0.10, 0.03, name="flat", mass=0.15)
    cfg = GraspConfig()
    grasps = generate_grasps(box, rg6, cfg, seed=1)
    rest = box.rest_poses()
    T = rest.T[rest.prob >= cfg.rest_min_prob]
    per_pose = usable_at_rest(grasps.poses, grasps.widths, rg6, T, cfg).sum(axis=0)
    old = generate_grasps(box, rg6, QUALITY_ONLY, seed=1)
    before = usable_at_rest(old.poses, old.widths, rg6, T, cfg).sum(axis=0)
    flat = np.abs(T[:, 2, 2]) > 0.99  # lying on a large face: the likely poses
    assert flat.sum() == 2 and np.all(per_pose[flat] >= 10)
    assert np.all(per_pose[flat] > before[flat])


def test_usable_at_rest_is_the_table_and_the_approach(rg6, tool) -> None:
    cfg = GraspConfig()
    grasps = generate_grasps(tool, rg6, QUALITY_ONLY, seed=2)
    high = _upright(tool)
    high[0, 2, 3] += 0.5  # the object half a metre above the plane: only the approach counts
    usable = usable_at_rest(grasps.poses, grasps.widths, rg6, high, cfg)[:, 0]
    np.testing.assert_array_equal(usable, grasps.approaches[:, 2] <= cfg.rest_max_approach_z)
    low = usable_at_rest(grasps.poses, grasps.widths, rg6, _upright(tool), cfg)[:, 0]
    assert np.all(usable[low]) and low.sum() < usable.sum()


def test_no_grasp_holds_less_than_the_closed_pads(rg6) -> None:
    plate = cuboid(0.12, 0.04, 0.006, name="plate", mass=0.05)
    grasps = generate_grasps(plate, rg6, GraspConfig(), seed=0)
    assert len(grasps) and np.all(grasps.widths >= GraspConfig().min_object_width)
    old = generate_grasps(plate, rg6, QUALITY_ONLY, seed=0)
    assert np.any(old.widths < 0.0084)  # across the 6 mm thickness


def test_the_closing_linkage_must_not_meet_the_object(rg6) -> None:
    """The search tests the finger and palm boxes at the opening; the RG6's brackets and links
    sweep inwards while it closes, and on a concave object meet what the fingers missed (a
    drill lying on its side stopped the fingers at 124 mm on a 116 mm grasp)."""
    from mobigrasp.grasping.generate import sweep_clear
    from mobigrasp.grasping.hand_boxes import HAND_PARTS, hand_boxes

    cfg = GraspConfig()
    G = np.eye(4)[None]
    width = np.array([0.05])
    c, _, _ = hand_boxes(rg6, G, width + cfg.sweep_clearance)
    link = HAND_PARTS.index("linkage")
    between_pads = np.zeros((1, 3))  # the object itself, between the pads
    assert sweep_clear(between_pads, G, width, rg6, cfg)[0]
    assert not sweep_clear(np.vstack([between_pads, c[0, link]]), G, width, rg6, cfg)[0]
    # a point where the link is only once the hand has closed is found as well
    closed, _, _ = hand_boxes(rg6, G, width)
    fwd = float(rg6.tcp_depth(width[0]) - rg6.tcp_depth(width[0] + cfg.sweep_clearance))
    late = closed[0, link] + np.array([fwd, 0.0, 0.0])
    assert not sweep_clear(np.vstack([between_pads, late]), G, width, rg6, cfg)[0]
