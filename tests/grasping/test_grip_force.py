"""The grip force from the object's weight: soft on light objects, enough on heavy ones."""

from __future__ import annotations

import pytest

from mobigrasp.grasping import get_gripper
from mobigrasp.grasping.gripper import GRAVITY, friction_capacity, grip_force_for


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
