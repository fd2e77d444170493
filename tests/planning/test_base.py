"""Base paths around the table, base placement, whole-body plans and their energy."""

from __future__ import annotations

import numpy as np
import pytest
from planning_scene import Q_READY, TABLE_TOP, box_grasps

from mobigrasp.errors import PlanningError
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.planning import (
    BasePlacementConfig,
    Box,
    candidate_base_poses,
    choose_grasp,
    gravity_torques,
    plan_base_path,
    plan_motion,
    rect_overlap,
)
from mobigrasp.planning.base_path import trapezoid_duration
from mobigrasp.planning.energy import arm_energy

TABLE_C, TABLE_H = np.array([1.0, 0.0]), np.array([0.4, 0.6])


@pytest.fixture()
def world_table() -> Box:
    return Box.table(TABLE_C, 2 * TABLE_H, TABLE_TOP, frame="world")


def _world_grasps(centre) -> GraspSet:
    g = box_grasps(np.asarray(centre, float), 0.15)
    return GraspSet(g.poses, g.widths, g.quality, g.sim_success, "rg6", "world")


def test_rect_overlap_agrees_with_sampling() -> None:
    rng = np.random.default_rng(1)
    u = np.stack(np.meshgrid(np.linspace(-1, 1, 21), np.linspace(-1, 1, 21)), -1).reshape(-1, 2)
    for _ in range(300):
        c1, c2 = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        y1, y2 = rng.uniform(-np.pi, np.pi, 2)
        h1, h2 = rng.uniform(0.05, 0.6, 2), rng.uniform(0.05, 0.6, 2)
        R1 = np.array([[np.cos(y1), -np.sin(y1)], [np.sin(y1), np.cos(y1)]])
        R2 = np.array([[np.cos(y2), -np.sin(y2)], [np.sin(y2), np.cos(y2)]])
        pts = c1 + (u * h1) @ R1.T
        inside = np.all(np.abs((pts - c2) @ R2) <= h2, axis=1).any()
        if inside:
            assert rect_overlap(c1, y1, h1, c2, y2, h2)


def _assert_path_clear(path, margin: float = 0.05) -> None:
    fh = np.array([0.45, 0.29])
    prev = None
    for s in path.segments:
        if prev is not None:
            np.testing.assert_allclose(s.start, prev, atol=1e-9)
        x0, y0, a0 = s.start
        x1, y1, a1 = s.end
        if s.kind == "drive":
            assert abs(a1 - a0) < 1e-9
            heading = np.array([np.cos(a0), np.sin(a0)])
            step = np.array([x1 - x0, y1 - y0])
            np.testing.assert_allclose(step, s.amount * heading, atol=1e-9)  # no sideways motion
            for t in np.linspace(0, 1, 50):
                p = np.array([x0, y0]) + t * step
                assert not rect_overlap(p, a0, fh, TABLE_C, 0.0, TABLE_H + margin - 1e-6)
        else:
            assert (x0, y0) == pytest.approx((x1, y1))
            for t in np.linspace(0, 1, 50):
                assert not rect_overlap(
                    (x0, y0), a0 + t * s.amount, fh, TABLE_C, 0.0, TABLE_H + margin - 1e-6
                )
        prev = s.end


@pytest.mark.parametrize(
    ("start", "goal"),
    [
        ((-1.0, 0.0, 0.0), (3.0, 0.2, np.pi)),
        ((1.0, -1.5, 0.5), (1.0, 1.15, -np.pi / 2)),
        ((-0.2, 0.0, 0.0), (-0.2, 0.9, 0.0)),
    ],
)
def test_base_path_goes_around_the_table(start, goal) -> None:
    path = plan_base_path(start, goal, TABLE_C, 0.0, TABLE_H)
    _assert_path_clear(path)
    np.testing.assert_allclose(path.segments[-1].end[:2], goal[:2], atol=1e-9)
    assert np.cos(path.segments[-1].end[2] - goal[2]) == pytest.approx(1.0)
    assert path.distance >= np.hypot(goal[0] - start[0], goal[1] - start[1]) - 1e-9
    assert path.duration > 0


def test_base_path_refuses_a_start_in_the_table() -> None:
    with pytest.raises(PlanningError, match="overlaps the table"):
        plan_base_path((1.0, 0.0, 0.0), (3.0, 0.0, 0.0), TABLE_C, 0.0, TABLE_H)


def test_trapezoid_profile_covers_the_distance() -> None:
    for d in (0.1, 0.5, 3.0):
        t, v = trapezoid_duration(d, 1.1, 2.0)
        # area under the velocity profile = distance
        assert v * (t - v / 2.0) == pytest.approx(d)
        assert v <= 1.1 + 1e-12


def test_candidates_are_clear_of_the_table(model, world_table) -> None:
    P = candidate_base_poses(world_table, model)
    assert len(P) > 50
    for p in P:
        assert not rect_overlap(p[:2], p[2], [0.45, 0.29], TABLE_C, 0.0, TABLE_H)
    target = np.array([0.9, 0.2])
    Pt = candidate_base_poses(world_table, model, target_xy=target)
    facing = np.arctan2(target[1] - Pt[:, 1], target[0] - Pt[:, 0])
    n_facing = np.sum(np.cos(Pt[:, 2] - facing) > 1 - 1e-9)
    assert len(Pt) > len(P) and n_facing >= len(Pt) - len(P)
    room = BasePlacementConfig(room=(-3.0, 3.0, -0.9, 3.0))
    Pr = candidate_base_poses(world_table, model, room)
    assert len(Pr) < len(P) and np.all(Pr[:, 1] > -0.9)


def test_plan_motion_stays_when_reachable(model, world_table) -> None:
    plan = plan_motion(
        _world_grasps([0.8, 0.0, TABLE_TOP + 0.075]), model, (-0.2, 0.0, 0.0), Q_READY, world_table
    )
    assert plan.base_distance == 0 and plan.base_path.segments == ()
    assert plan.energy_base == 0 and plan.energy_arm > 0
    np.testing.assert_allclose(plan.arm.q[0], Q_READY, atol=1e-12)
    np.testing.assert_allclose(plan.arm.q[-1], plan.grasp.path.retreat[-1], atol=1e-9)
    assert plan.arm.limit_ratios(model.kin)[0] <= 1 + 1e-9
    assert plan.arm.limit_ratios(model.kin)[1] <= 1 + 1e-9
    assert plan.arm_joint_travel == pytest.approx(np.abs(np.diff(plan.arm.q, axis=0)).sum())
    assert set(plan.summary()) >= {"base_distance_m", "arm_joint_travel_rad", "energy_J"}


def test_plan_motion_moves_the_base_only_as_needed(model, world_table) -> None:
    from mobigrasp.geometry import RigidTransform
    from mobigrasp.planning import Scene
    from mobigrasp.robot import planar_pose_matrix

    grasps = _world_grasps([0.75, 0.3, TABLE_TOP + 0.075])
    start = np.array([-2.0, 0.3, 0.0])
    plan = plan_motion(grasps, model, start, Q_READY, world_table)
    assert 0 < plan.base_distance < 2.0
    _assert_path_clear(plan.base_path)
    assert plan.energy_base > 0 and plan.duration > plan.base_path.duration
    # it drove straight in and stopped where the arm first reaches: 10 cm less fails
    goal = np.array(plan.base_goal)
    assert abs(goal[1] - 0.3) < 1e-9 and np.cos(goal[2]) == pytest.approx(1.0)
    short = goal.copy()
    short[0] -= BasePlacementConfig().spacing
    T = RigidTransform(planar_pose_matrix(*short), "world", "base")
    scene = Scene(table=world_table, frame="world").moved(T.inverse().matrix, "base")
    with pytest.raises(PlanningError):
        choose_grasp(grasps.transformed(T.inverse()), model, Q_READY, scene)


def test_plan_motion_refuses_impossible_objects(model, world_table) -> None:
    with pytest.raises(PlanningError, match="under the table"):
        plan_motion(_world_grasps([1.0, 0.0, 0.3]), model, (-1.0, 0.0, 0.0), Q_READY, world_table)
    cfg = BasePlacementConfig(room=(-2.0, 2.0, -2.0, 2.0))
    with pytest.raises(PlanningError, match="outside the room"):
        plan_motion(
            _world_grasps([1.0, 3.0, 0.8]),
            model,
            (-1.0, 0.0, 0.0),
            Q_READY,
            world_table,
            config=cfg,
        )


def test_gravity_torques_are_the_gradient_of_potential_energy(model) -> None:
    kin = model.kin
    rng = np.random.default_rng(2)

    def potential(q):
        F = kin.link_frames(q)
        o = F[:, :3, 3]
        com = (o[:-1] + o[1:]) / 2
        tcp = F[6, :3, 3] + 0.2 * F[6, :3, 2]
        return 9.81 * (kin.link_masses @ com[:, 2] + 1.25 * tcp[2])

    for q in rng.uniform(-np.pi, np.pi, (5, 6)):
        tau = gravity_torques(kin, q, tcp_mass=1.25)[0]
        h = 1e-6
        num = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(6)]
        np.testing.assert_allclose(tau, num, atol=1e-5)
    q = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])  # arm straight up
    assert np.abs(gravity_torques(kin, q)[0, :3]).max() < 1e-9


def test_arm_energy_is_symmetric_and_zero_for_pure_wrist_roll(model) -> None:
    kin = model.kin
    q = np.linspace(Q_READY, Q_READY + np.array([0.5, 0.3, -0.2, 0.1, 0.4, 0.0]), 100)
    assert arm_energy(kin, q) == pytest.approx(arm_energy(kin, q[::-1]))
    assert arm_energy(kin, q) > 0
    roll = np.linspace(Q_READY, Q_READY + np.array([0, 0, 0, 0, 0, 2.0]), 50)
    assert arm_energy(kin, roll) == pytest.approx(0.0, abs=1e-9)


def test_transfer_goes_over_the_table_when_the_direct_move_collides(model) -> None:
    from planning_scene import grasp_frame

    from mobigrasp.planning import Scene, check_configurations, time_joint_move

    table = Box.table((1.05, 0.0), (0.8, 1.2), TABLE_TOP, frame="world")  # base at the origin
    grasps = _world_grasps([0.8, -0.3, TABLE_TOP + 0.075])
    # the hand starts low over the table, 0.65 m to the side of the object
    G = grasp_frame(
        np.array([0.0, 0.0, -1.0]),
        np.array([0.0, 1.0, 0.0]),
        np.array([0.75, 0.35, TABLE_TOP + 0.04]),
    )
    q0 = model.kin.ik_closest(model.flange_targets(G, 0.16)[0], Q_READY)
    plan = plan_motion(grasps, model, (0.0, 0.0, 0.0), q0, table, width_current=0.16)
    assert plan.base_distance == 0 and not plan.notes
    assert list(plan.arm_pieces)[:3] == ["retract", "to_via", "to_pregrasp"]
    scene = Scene(table=table, frame="world").moved(np.eye(4), "base")
    k_via = plan.arm_pieces["to_via"]
    ok, why = check_configurations(model, plan.arm.q[: k_via + 1], 0.16, scene)
    assert ok.all(), why
    k_app = plan.arm_pieces["approach"]
    ok, why = check_configurations(
        model, plan.arm.q[k_via : k_app + 1], plan.grasp.width_open, scene
    )
    assert ok.all(), why
    direct = time_joint_move(model.kin, q0, plan.grasp.path.q_pregrasp)
    assert not check_configurations(model, direct.q, plan.grasp.width_open, scene)[0].all()
    np.testing.assert_allclose(plan.arm.q[k_app], plan.grasp.path.q_pregrasp, atol=1e-9)


def test_base_path_stays_in_the_room() -> None:
    # a wall just beyond the table's +y side: the path must go round the -y side
    room = (-3.0, 4.0, -3.0, 1.3)
    path = plan_base_path((-1.0, 0.0, 0.0), (3.0, 0.0, np.pi), TABLE_C, 0.0, TABLE_H, room=room)
    _assert_path_clear(path)
    wp = path.waypoints
    assert np.all(wp[:, 1] <= 0.0 + 1e-9)
    fh = np.array([0.45, 0.29])
    for x, y, yaw in wp:
        R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        corners = np.array([x, y]) + (np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * fh) @ R.T
        assert np.all(corners[:, 1] <= room[3] + 1e-9)
    with pytest.raises(PlanningError, match="room"):
        plan_base_path(
            (-1.0, 0.0, 0.0), (3.0, 0.0, 0.0), TABLE_C, 0.0, TABLE_H, room=(-3.0, 2.0, -3.0, 3.0)
        )


def test_an_outstretched_arm_keeps_the_base_off_the_table(model, world_table) -> None:
    from planning_scene import grasp_frame

    from mobigrasp.planning import Scene, check_configurations
    from mobigrasp.robot import planar_pose_matrix

    # the hand held 1.2 m ahead of the base centre, below the table top
    G = grasp_frame(
        np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([1.2, 0.0, TABLE_TOP - 0.05])
    )
    q_out = model.kin.ik_closest(model.flange_targets(G, 0.16)[0], Q_READY)
    grasps = _world_grasps([1.0, 0.3, TABLE_TOP + 0.075])
    plan = plan_motion(grasps, model, (-2.0, 0.3, 0.0), q_out, world_table, width_current=0.16)
    for x, y, yaw in plan.base_path.waypoints[1:]:
        scene = Scene(table=world_table, frame="world").moved(
            np.linalg.inv(planar_pose_matrix(x, y, yaw)), "base"
        )
        ok, why = check_configurations(model, q_out, 0.16, scene)
        assert ok[0], why
    # with the arm folded the base drives straight up to the table; with it out, it must not
    folded = plan_motion(grasps, model, (-2.0, 0.3, 0.0), Q_READY, world_table)
    assert plan.base_distance > folded.base_distance
    T = np.linalg.inv(planar_pose_matrix(*folded.base_goal))
    scene = Scene(table=world_table, frame="world").moved(T, "base")
    assert not check_configurations(model, q_out, 0.16, scene)[0][0]


def test_plan_waypoints_pass_a_driver_speed_check(model, world_table) -> None:
    plan = plan_motion(
        _world_grasps([0.75, 0.3, TABLE_TOP + 0.075]), model, (-2.0, 0.3, 0.0), Q_READY, world_table
    )
    speed = np.abs(np.diff(plan.arm.q, axis=0)) / np.diff(plan.arm.times)[:, None]
    assert np.all(speed <= model.kin.qd_max * (1 + 1e-9))
    assert np.all(model.kin.within_limits(plan.arm.q))


def test_arm_segments_split_the_trajectory_for_execution(model, world_table) -> None:
    plan = plan_motion(
        _world_grasps([0.8, 0.0, TABLE_TOP + 0.075]), model, (-0.2, 0.0, 0.0), Q_READY, world_table
    )
    first = next(iter(plan.arm_pieces))
    reach = plan.arm_segment(first, "approach")
    after = plan.arm_segment("lift", "retreat")
    np.testing.assert_allclose(reach.q[0], Q_READY, atol=1e-12)
    np.testing.assert_allclose(reach.q[-1], plan.grasp.path.q_grasp, atol=1e-9)
    np.testing.assert_allclose(after.q[0], plan.grasp.path.lift[0], atol=1e-9)
    np.testing.assert_allclose(after.q[-1], plan.arm.q[-1], atol=1e-12)
    assert reach.times[0] == 0 and after.times[0] == 0
    assert reach.duration + after.duration == pytest.approx(plan.arm.duration)
    with pytest.raises(PlanningError, match="no arm piece"):
        plan.arm_segment("dance")


def test_a_transfer_that_collides_is_refused_and_the_next_branch_or_grasp_is_tried(model) -> None:
    from planning_scene import grasp_frame

    from mobigrasp.planning import (
        ArmMotionConfig,
        Scene,
        check_configurations,
        choose_grasp,
        plan_transfer,
    )

    table = Box.table((1.05, 0.0), (0.8, 1.2), TABLE_TOP, frame="base")
    scene = Scene(table=table)
    G = grasp_frame(
        np.array([0.0, 0.0, -1.0]),
        np.array([0.0, 1.0, 0.0]),
        np.array([0.75, 0.35, TABLE_TOP + 0.04]),
    )
    q0 = model.kin.ik_closest(model.flange_targets(G, 0.16)[0], Q_READY)
    g = box_grasps(np.array([0.8, -0.3, TABLE_TOP + 0.075]), 0.15)
    choice = choose_grasp(g, model, q0, scene, width_current=0.16)
    path = choice.path
    args = (model, q0, 0.16, path.q_pregrasp, path.T_base_pregrasp, path.width_open, scene)
    # the direct move sweeps the hand through the table: without via points there is no transfer
    with pytest.raises(PlanningError, match="collides"):
        plan_transfer(*args, ArmMotionConfig(via_heights=()))
    pieces = plan_transfer(*args, ArmMotionConfig())
    assert [n for n, _ in pieces] == ["retract", "to_via", "to_pregrasp"]
    for name, piece in pieces:
        w = 0.16 if name == "retract" else path.width_open  # the hand opens after retracting
        ok, why = check_configurations(model, piece.q, w, scene)
        assert ok.all(), (name, why)
    # a refused branch: grasp choice goes on to the next branch or grasp, and says why
    refused: list[int] = []

    def accept(p) -> str:
        if not refused:
            refused.append(1)
            return "refused by the test"
        return ""

    other = choose_grasp(g, model, q0, scene, width_current=0.16, accept_path=accept)
    assert refused
    same = other.index == choice.index
    assert not same or np.abs(other.path.q_pregrasp - path.q_pregrasp).max() > 1e-6
    if not same:
        rec = {r.index: r for r in other.records}[choice.index]
        assert "refused by the test" in rec.reason
    # nothing accepted: a PlanningError that names the reason
    with pytest.raises(PlanningError, match="nothing goes"):
        choose_grasp(g, model, q0, scene, width_current=0.16, accept_path=lambda p: "nothing goes")
