"""Grasp frame <-> GPD hands (approach, binormal, axis; hand bottom) and the thesis' rows."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mobigrasp.errors import GraspError
from mobigrasp.geometry import grasps_from_rows14
from mobigrasp.grasping import (
    GpdHands,
    GraspSet,
    gpd_hand,
    gpd_rows_from_grasps,
    grasp_set_from_rows14,
    grasps_from_gpd,
    grasps_from_gpd_rows,
    rg6,
    rows14_from_grasp_set,
    to_gpd,
)


def _grasps(gripper: str, n: int = 50, seed: int = 0) -> GraspSet:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = rng.uniform(-0.1, 0.1, (n, 3))
    return GraspSet(T, rng.uniform(0.0, 0.1, n), rng.random(n), None, gripper)


@pytest.mark.parametrize("make", [rg6, gpd_hand])
def test_gpd_round_trip(make) -> None:
    gripper = make()
    g = _grasps(gripper.name)
    h = to_gpd(g, gripper)
    np.testing.assert_allclose(h.rotations, g.poses[:, :3, :3])
    np.testing.assert_allclose(np.cross(h.approach, h.binormal), h.axis, atol=1e-12)
    # the bottom lies finger_depth(width) behind the centre, along the approach
    back = np.sum((g.centers - h.bottoms) * h.approach, axis=1)
    np.testing.assert_allclose(back, gripper.finger_depth(g.widths))
    np.testing.assert_allclose(np.cross(g.centers - h.bottoms, h.approach), 0.0, atol=1e-12)
    g2 = grasps_from_gpd(h, gripper)
    np.testing.assert_allclose(g2.poses, g.poses, atol=1e-12)
    np.testing.assert_allclose(g2.widths, g.widths)
    g3 = grasps_from_gpd_rows(gpd_rows_from_grasps(g, gripper), gripper)
    np.testing.assert_allclose(g3.poses, g.poses, atol=1e-12)
    np.testing.assert_allclose(g3.quality, g.quality)


def test_rg6_bottom_moves_with_the_width() -> None:
    g = GraspSet(np.tile(np.eye(4), (2, 1, 1)), [0.02, 0.15], [1.0, 1.0], None, "rg6")
    h = to_gpd(g, rg6())
    # approach is +x: the bottom is at -finger_depth(w); the wide grasp's palm is much closer
    assert h.bottoms[0, 0] == pytest.approx(-float(rg6().finger_depth(0.02)))
    assert h.bottoms[1, 0] - h.bottoms[0, 0] > 0.03


def test_gpd_refuses_left_handed_and_wrong_gripper() -> None:
    g = _grasps("rg6", 3)
    with pytest.raises(GraspError, match="'rg6' gripper, not 'gpd'"):
        to_gpd(g, gpd_hand())
    h = to_gpd(g, rg6())
    bad = GpdHands(h.bottoms, h.approach, h.binormal, -h.axis, h.widths, h.scores)
    with pytest.raises(GraspError, match="left-handed"):
        grasps_from_gpd(bad, rg6())
    with pytest.raises(GraspError, match=r"\(N, 14\)"):
        grasps_from_gpd_rows(np.zeros((2, 15)), rg6())


def test_rows14_round_trip() -> None:
    g = _grasps("rg6")
    rows = rows14_from_grasp_set(g)
    assert rows.shape == (50, 14)
    T, _, _ = grasps_from_rows14(rows)
    np.testing.assert_array_equal(T, g.poses)
    g2 = grasp_set_from_rows14(rows, "rg6")
    np.testing.assert_array_equal(g2.poses, g.poses)
    np.testing.assert_array_equal(g2.widths, g.widths)
    np.testing.assert_array_equal(g2.quality, g.quality)
    # the rotation is row-major in the first 12 numbers with the translation in 4, 8, 12
    np.testing.assert_array_equal(rows[:, [3, 7, 11]], g.centers)
    np.testing.assert_array_equal(rows[:, 0:3], g.poses[:, 0, :3])
    with pytest.raises(GraspError, match="14"):
        grasp_set_from_rows14(np.zeros((2, 12)))
