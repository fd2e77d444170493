"""Straight-line paths follow the line with continuous branches; timing keeps the limits."""

from __future__ import annotations

import numpy as np
import pytest
from planning_scene import Q_READY, TABLE_TOP, grasp_frame

from mobigrasp.errors import PlanningError
from mobigrasp.planning import (
    CartesianConfig,
    JointTrajectory,
    concatenate,
    follow_line,
    line_poses,
    plan_grasp_path,
    time_joint_move,
    time_path,
)


def _top_grasp(x: float = 0.85, y: float = 0.1) -> np.ndarray:
    return grasp_frame(
        np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]), np.array([x, y, TABLE_TOP + 0.10])
    )


def test_line_poses_are_evenly_spaced_and_keep_rotations() -> None:
    A = _top_grasp()
    B = grasp_frame(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), A[:3, 3] + 0.2)
    P = line_poses(A, B, 0.01, 0.05)
    np.testing.assert_allclose(P[0], A, atol=1e-12)
    np.testing.assert_allclose(P[-1], B, atol=1e-12)
    steps = np.linalg.norm(np.diff(P[:, :3, 3], axis=0), axis=1)
    assert steps.max() <= 0.01 + 1e-12 and np.ptp(steps) < 1e-12
    for R in P[:, :3, :3]:
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # collinear positions
    d = P[:, :3, 3] - A[:3, 3]
    u = (B[:3, 3] - A[:3, 3]) / np.linalg.norm(B[:3, 3] - A[:3, 3])
    np.testing.assert_allclose(np.cross(d, u), 0.0, atol=1e-12)


def test_grasp_path_reaches_grasp_and_tcp_moves_with_the_width(model) -> None:
    G = _top_grasp()
    cfg = CartesianConfig()
    path = plan_grasp_path(model, G, 0.08, 0.05, Q_READY, cfg)
    # the hand's grasp frame at the end of the approach is the grasp, at the open width
    np.testing.assert_allclose(model.grasp_frames(path.q_grasp, 0.08), G, atol=1e-9)
    # pre-grasp is backed off along the approach axis
    pre = model.grasp_frames(path.q_pregrasp, 0.08)
    np.testing.assert_allclose(pre[:3, 3], G[:3, 3] - cfg.pregrasp_distance * G[:3, 0], atol=1e-9)
    # every approach sample lies on the straight line
    frames = model.grasp_frames(path.approach, 0.08)
    off = frames[:, :3, 3] - G[:3, 3]
    np.testing.assert_allclose(np.cross(off, G[:3, 0]), 0.0, atol=1e-9)
    # closing does not move the flange: lift starts where the approach ended
    np.testing.assert_allclose(path.lift[0], path.approach[-1], atol=1e-9)
    lifted = model.grasp_frames(path.lift[-1], 0.05)
    closed_centre = (
        G[:3, 3] + (model.gripper.tcp_depth(0.05) - model.gripper.tcp_depth(0.08)) * G[:3, 0]
    )
    np.testing.assert_allclose(
        lifted[:3, 3], closed_centre + np.array([0, 0, cfg.lift_height]), atol=1e-9
    )
    for seg in path.segments.values():
        assert np.abs(np.diff(seg, axis=0)).max() <= cfg.max_joint_step
    assert path.joint_travel > 0


def test_follow_line_refuses_a_branch_flip(model) -> None:
    # a line straight through the base axis must flip the shoulder
    A = grasp_frame(
        np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]), np.array([0.5, 0.3, 1.0])
    )
    B = A.copy()
    B[:3, 3] = [-0.2, -0.3, 1.0]
    flange = model.flange_targets(line_poses(A, B, 0.01, 0.05), 0.05)
    q0 = model.kin.ik_closest(flange[0], Q_READY)
    with pytest.raises(PlanningError, match=r"branch flip|leaves the straight line|unreachable"):
        follow_line(model, flange, q0, CartesianConfig())


def test_unreachable_grasp_is_refused_with_reason(model) -> None:
    G = _top_grasp(x=2.5)
    with pytest.raises(PlanningError, match="unreachable"):
        plan_grasp_path(model, G, 0.08, 0.05, Q_READY)


def _fd_check(traj: JointTrajectory, kin) -> None:
    qd, qdd = traj.limit_ratios(kin)
    assert qd <= 1.0 + 1e-9 and qdd <= 1.0 + 1e-9, (qd, qdd)
    # the waypoints' own speeds (what a robot driver checks) keep the limits too, and the
    # samples agree with their derivatives (finite differences, sample-rate tolerance)
    dt = np.diff(traj.times)
    v_fd = np.diff(traj.q, axis=0) / dt[:, None]
    assert np.max(np.abs(v_fd) / kin.qd_max) <= 1.0 + 1e-9
    np.testing.assert_allclose(v_fd, (traj.qd[1:] + traj.qd[:-1]) / 2, atol=0.02)


def test_joint_move_within_limits_and_straight(model) -> None:
    kin = model.kin
    q1 = Q_READY + np.array([1.0, -0.4, 0.6, 0.3, -1.2, 2.0])
    tr = time_joint_move(kin, Q_READY, q1)
    np.testing.assert_allclose(tr.q[0], Q_READY, atol=1e-12)
    np.testing.assert_allclose(tr.q[-1], q1, atol=1e-9)
    np.testing.assert_allclose(tr.qd[[0, -1]], 0.0, atol=1e-9)
    # phase synchronised: every sample on the joint-space line
    u = (q1 - Q_READY) / np.linalg.norm(q1 - Q_READY)
    off = tr.q - Q_READY
    np.testing.assert_allclose(off - np.outer(off @ u, u), 0.0, atol=1e-6)
    _fd_check(tr, kin)


def test_path_timing_within_limits_and_on_the_path(model) -> None:
    kin = model.kin
    path = plan_grasp_path(model, _top_grasp(), 0.08, 0.05, Q_READY)
    for seg in path.segments.values():
        tr = time_path(kin, seg)
        np.testing.assert_allclose(tr.q[0], seg[0], atol=1e-9)
        np.testing.assert_allclose(tr.q[-1], seg[-1], atol=1e-9)
        assert tr.duration > 0
        _fd_check(tr, kin)
        # the spline passes near the IK samples: the hand stays on the line
        T = model.grasp_frames(tr.q, 0.08)
        line = model.grasp_frames(seg, 0.08)[:, :3, 3]
        d = np.linalg.norm(T[:, None, :3, 3] - line[None], axis=-1).min(axis=1)
        assert d.max() < 0.01
    full = concatenate(
        [time_joint_move(kin, Q_READY, path.q_pregrasp), time_path(kin, path.approach)]
    )
    assert np.all(np.diff(full.times) > 0)
    _fd_check(full, kin)


def test_timing_with_higher_acceleration_is_faster(model) -> None:
    from mobigrasp.planning import dora_planning_model

    fast = dora_planning_model(qdd_max=10.0)
    path = plan_grasp_path(model, _top_grasp(), 0.08, 0.05, Q_READY)
    assert (
        time_path(fast.kin, path.approach).duration < time_path(model.kin, path.approach).duration
    )


def test_concatenate_refuses_gaps(model) -> None:
    a = time_joint_move(model.kin, Q_READY, Q_READY + 0.1)
    b = time_joint_move(model.kin, Q_READY, Q_READY - 0.1)
    with pytest.raises(PlanningError, match="do not join"):
        concatenate([a, b])
