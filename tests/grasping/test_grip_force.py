"""The grip force from the object's weight: soft on light objects, enough on heavy ones."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.grasping import get_gripper
from mobigrasp.grasping.gripper import GRAVITY, friction_capacity, gravity_lever, grip_force_for


def test_the_force_holds_the_weight_with_the_safety_to_spare() -> None:
    rg6 = get_gripper("rg6")
    assert grip_force_for(0.025, 0.8, rg6, 4.0) == rg6.min_force  # a foam brick: 25 N
    f = grip_force_for(2.0, 0.8, rg6, 4.0)  # 2 kg: 4 x 19.6 N / 1.6 = 49 N
    assert f == pytest.approx(4.0 * 2.0 * GRAVITY / 1.6)
    assert friction_capacity(0.8, f) == pytest.approx(4.0 * 2.0 * GRAVITY)
    assert grip_force_for(20.0, 0.8, rg6, 4.0) == rg6.max_force  # never beyond the gripper
    assert grip_force_for(1.0, 0.0, rg6, 4.0) == rg6.max_force  # no friction: all it has


def test_the_default_pipeline_weighs_and_the_thesis_recipe_does_not() -> None:
    from mobigrasp.pipeline import pipeline_preset

    assert pipeline_preset("default").grip_force_rule == "weight"
    thesis = pipeline_preset("thesis")
    assert thesis.grip_force_rule == "fixed" and thesis.grip_force == 60.0


def test_the_weights_moment_about_the_closing_axis_raises_the_force() -> None:
    rg6 = get_gripper("rg6")
    held = grip_force_for(0.95, 0.8, rg6, 4.0)  # a drill's weight alone: the 25 N floor
    assert held == rg6.min_force
    # held 5 cm beside its centre of mass: each pad resists turning by mu F over a line
    # contact's mean lever (pad_length / 4) and by MuJoCo's torsional friction (0.01 m)
    f = grip_force_for(0.95, 0.8, rg6, 4.0, lever=0.05, torsion=0.01)
    expect = 4.0 * 0.95 * GRAVITY * 0.05 / (2 * (0.8 * rg6.pad_length / 4 + 0.01))
    assert f == pytest.approx(min(expect, rg6.max_force)) and f > 2 * held
    assert grip_force_for(0.95, 0.8, rg6, 4.0, lever=0.0, torsion=0.01) == held  # no moment
    assert grip_force_for(0.95, 0.8, rg6, 4.0, lever=-0.05, torsion=0.01) == f  # either side


def test_gravity_lever_is_the_horizontal_offset_across_the_closing_axis() -> None:
    T = np.eye(4)  # approach x, closing y, hand axis z; gravity along -z
    down = np.array([0.0, 0.0, -1.0])
    assert gravity_lever(T, [0.07, 0.0, 0.0], down) == pytest.approx(0.07)  # ahead: turns it
    assert gravity_lever(T, [0.0, 0.05, 0.0], down) == pytest.approx(0.0)  # along the axis
    assert gravity_lever(T, [0.0, 0.0, -0.2], down) == pytest.approx(0.0)  # hanging below
    # the same grasp and centre of mass seen from a turned frame give the same lever
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, [0.4, -0.2, 1.3]
    c = np.array([0.03, 0.02, -0.01])
    assert gravity_lever(M @ T, M[:3, :3] @ c + M[:3, 3], R @ down) == pytest.approx(
        gravity_lever(T, c, down)
    )
