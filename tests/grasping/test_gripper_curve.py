"""The RG6 width curve and the width-dependent TCP, against the public figures."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.errors import ConfigError, GraspError
from mobigrasp.grasping.gripper import get_gripper, gpd_hand, rg6


def test_rg6_curve_matches_public_figures() -> None:
    g = rg6()
    w = np.linspace(0.0, 0.160, 33)
    theta = g.finger_angle(w)
    # width = 8.4 mm + 160 mm sin(theta), depth = 80 mm cos(theta)
    np.testing.assert_allclose(0.0084 + 0.160 * np.sin(theta), w, atol=1e-12)
    np.testing.assert_allclose(g.finger_depth(w), 0.080 * np.cos(theta), atol=1e-12)
    travel = g.finger_depth(0.0) - g.finger_depth(0.160)
    assert 0.050 < travel < 0.058  # "about 54 mm of depth travel over the stroke"
    assert np.all(np.diff(g.finger_depth(w[w > 0.01])) < 0)  # opening pulls the tips back


def test_tcp_depends_on_width_and_places_the_flange() -> None:
    g = rg6()
    for width in (0.02, 0.08, 0.15):
        T = g.T_grasp_flange(width)
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        # flange z is the approach (grasp x); the flange sits tcp_depth behind the grasp centre
        np.testing.assert_allclose(R[:, 2], [1.0, 0.0, 0.0])
        assert -T[0, 3] == pytest.approx(float(g.tcp_depth(width)))
    assert g.tcp_depth(0.02) - g.tcp_depth(0.15) > 0.03


def test_stroke_is_enforced() -> None:
    with pytest.raises(GraspError, match="outside the stroke"):
        rg6().finger_depth(0.2)
    with pytest.raises(GraspError):
        rg6().tcp_depth(np.nan)


def test_gpd_hand_is_rigid_and_lookup() -> None:
    g = gpd_hand()
    np.testing.assert_allclose(g.finger_depth([0.0, 0.05, 0.1]), g.fixed_depth)
    assert get_gripper("rg6").name == "rg6"
    with pytest.raises(ConfigError, match="known: rg6, gpd"):
        get_gripper("robotiq")


def test_hand_geometry_follows_width() -> None:
    g = rg6()
    narrow, wide = g.hand_geometry(0.03), g.hand_geometry(0.15)
    assert wide.hand_outer_diameter > narrow.hand_outer_diameter
    assert wide.hand_depth < narrow.hand_depth
