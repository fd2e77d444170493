"""Physics grasp validation: good grasps hold through the shake, bad ones do not, infeasible
objects are reported, and results are reproducible for a seed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mobigrasp.errors import ConfigError, FrameMismatchError
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.objects import cuboid, cylinder
from mobigrasp.sim.validation import (
    ValidationConfig,
    friction_capacity,
    validate_grasps,
    validate_many,
)

# short but complete trials: every phase runs, the shake visits all six axes (one 5 Hz cycle
# each, peak accelerations about 0.5 g and 60 rad/s^2)
FAST = ValidationConfig(
    trials=2,
    shake_duration=1.2,
    shake_frequency=5.0,
    shake_amplitude=0.004,
    shake_angle=0.05,
    close_time=0.3,
    lift_time=0.2,
    hold_time=0.1,
)


def side_grasp(z: float, y: float = 0.0) -> np.ndarray:
    """Approach along +x at height z, closing along y, fingers' height along z."""
    T = np.eye(4)
    T[:3, 3] = [0.0, y, z]
    return T


def top_grasp(z: float) -> np.ndarray:
    """Approach down (-z), closing along y."""
    T = np.eye(4)
    x, y = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    T[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    T[:3, 3] = [0.0, 0.0, z]
    return T


@pytest.fixture(scope="module")
def can():
    return cylinder(0.03, 0.12, mass=0.3, name="can")


def test_cylinder_grasped_at_its_middle_is_held_through_the_shake(can) -> None:
    grasps = GraspSet(np.stack([side_grasp(0.06), top_grasp(0.10)]), [0.06, 0.06], [1.0, 0.8])
    result = validate_grasps(can, grasps, FAST, seed=3)
    assert result.sim_success.tolist() == [1.0, 1.0]
    assert result.reasons == ("held 2/2", "held 2/2")
    assert all(r.success and r.reason == "held" for r in result.trials)
    # the pads ended at the cylinder's diameter and the object barely moved in the hand
    assert all(abs(r.width - 0.06) < 2e-3 for r in result.trials)
    assert all(r.slip < 0.01 for r in result.trials)
    assert result.grasps.sim_success.tolist() == [1.0, 1.0]
    assert result.object_reason is None
    # every phase ran to its end: approach 0.2 s, close, lift, six 0.2 s shakes, hold
    expected = 0.06 / 0.3 + 0.3 + 0.2 + 6 * 0.2 + 0.1
    assert all(r.sim_time == pytest.approx(expected, abs=0.005) for r in result.trials)


def test_grasp_at_empty_air_fails(can) -> None:
    grasps = GraspSet(side_grasp(0.06, y=0.25)[None], [0.06], [1.0])
    result = validate_grasps(can, grasps, FAST)
    assert result.sim_success.tolist() == [0.0]
    assert result.trials[0].reason.startswith("missed")
    assert result.trials[0].width < 0.01  # the fingers closed on nothing


def test_grasp_off_the_edge_is_not_held(can) -> None:
    # centre 4 cm beside the axis: only the rim of one side would be between the pads
    grasps = GraspSet(side_grasp(0.06, y=0.045)[None], [0.06], [0.3])
    result = validate_grasps(can, grasps, FAST)
    assert result.sim_success[0] < 0.5


def test_too_heavy_object_is_reported_without_simulating() -> None:
    brick = cylinder(0.03, 0.12, mass=30.0, name="lead")
    grasps = GraspSet(side_grasp(0.06)[None], [0.06], [1.0])
    cfg = dataclasses.replace(FAST, grip_force=100.0)
    assert brick.physical.mass * 9.81 > friction_capacity(brick, 100.0)
    result = validate_grasps(brick, grasps, cfg)
    assert result.object_reason is not None and result.object_reason.startswith("too heavy")
    assert "160.0 N" in result.object_reason  # 2 * 0.8 * 100 N
    # not simulated: untested (NaN, no physics evidence), not a failure
    assert np.isnan(result.sim_success).all() and result.trials == ()


def test_too_heavy_object_also_fails_in_physics() -> None:
    brick = cylinder(0.03, 0.12, mass=30.0, name="lead")
    grasps = GraspSet(side_grasp(0.06)[None], [0.06], [1.0])
    cfg = dataclasses.replace(FAST, trials=1, skip_infeasible=False)
    result = validate_grasps(brick, grasps, cfg)
    assert result.object_reason is not None and result.object_reason.startswith("too heavy")
    assert result.sim_success.tolist() == [0.0]
    assert "dropped" in result.trials[0].reason or "slipped" in result.trials[0].reason


def test_wider_than_the_stroke_is_reported() -> None:
    box = cuboid(0.2, 0.05, 0.1, mass=0.2, name="wide")
    T = top_grasp(0.07)
    T[:3, :3] = np.column_stack([[0, 0, -1.0], [1.0, 0, 0], [0, -1.0, 0]])  # close along x
    grasps = GraspSet(np.stack([T, top_grasp(0.07)]), [0.2, 0.05], [0.5, 0.5])
    result = validate_grasps(box, grasps, FAST)
    assert result.reasons[0].startswith("wider than the stroke")
    assert np.isnan(result.sim_success[0])  # not simulated: untested
    assert result.sim_success[1] == 1.0
    assert {r.grasp for r in result.trials} == {1}
    nan = validate_grasps(box, GraspSet(T[None], [np.nan], [0.5]), FAST)
    assert nan.reasons[0].startswith("invalid width") and np.isnan(nan.sim_success[0])


def test_same_seed_same_result_other_seed_other_perturbations(can) -> None:
    grasps = GraspSet(side_grasp(0.03)[None], [0.06], [1.0])
    cfg = dataclasses.replace(FAST, trials=3, shake_duration=0.0)
    a = validate_grasps(can, grasps, cfg, seed=7)
    b = validate_grasps(can, grasps, cfg, seed=7)
    c = validate_grasps(can, grasps, cfg, seed=8)
    assert a.trials == b.trials
    assert a.trials[0].offset == c.trials[0].offset == (0.0, 0.0, 0.0)  # first is nominal
    assert a.trials[1].offset != c.trials[1].offset
    offsets = np.array([r.offset for r in a.trials[1:]])
    assert np.all(np.abs(offsets) <= cfg.position_noise)
    assert all(0.8 <= r.friction_scale <= 1.2 for r in a.trials)


def test_start_inside_the_object_is_reported(can) -> None:
    # aimed 6 cm past the axis with no pre-grasp distance: the palm starts inside the can
    T = side_grasp(0.06)
    T[:3, 3] = [0.06, 0.0, 0.06]
    cfg = dataclasses.replace(FAST, trials=1, pregrasp_distance=0.0)
    result = validate_grasps(can, GraspSet(T[None], [0.06], [1.0]), cfg)
    assert result.trials[0].reason == "pre-grasp pose collides"
    assert result.sim_success.tolist() == [0.0]


def test_empty_grasp_set(can) -> None:
    result = validate_grasps(can, GraspSet.empty(), FAST)
    assert len(result.sim_success) == 0 and result.trials == () and result.object_reason is None


def test_bad_configuration_is_refused(can) -> None:
    grasps = GraspSet(side_grasp(0.06)[None], [0.06], [1.0])
    with pytest.raises(ConfigError, match="grip_force"):
        validate_grasps(can, grasps, dataclasses.replace(FAST, grip_force=300.0))
    with pytest.raises(ConfigError, match="linkage"):
        validate_grasps(
            can,
            dataclasses.replace(grasps, gripper="gpd"),
            dataclasses.replace(FAST, gripper="gpd"),
        )
    with pytest.raises(ConfigError, match="gripper 'gpd'"):
        validate_grasps(can, dataclasses.replace(grasps, gripper="gpd"), FAST)
    with pytest.raises(FrameMismatchError):
        validate_grasps(can, dataclasses.replace(grasps, frame="camera"), FAST)


def test_validate_many_matches_one_by_one(can) -> None:
    box = cuboid(0.05, 0.05, 0.1, mass=0.2, name="box")
    items = [
        (can, GraspSet(side_grasp(0.06)[None], [0.06], [1.0])),
        (box, GraspSet(side_grasp(0.05, y=0.2)[None], [0.05], [1.0])),
    ]
    cfg = dataclasses.replace(FAST, trials=1)
    many = validate_many(items, cfg, seed=1, backend="serial", progress=False)
    assert [r.object_name for r in many] == ["can", "box"]
    assert many[0].sim_success.tolist() == [1.0] and many[1].sim_success.tolist() == [0.0]
    one = validate_grasps(box, items[1][1], cfg, seed=1)
    assert one.trials == many[1].trials
    assert many[0].summary()["reasons"] == {"held": 1}
