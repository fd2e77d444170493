"""DLS differential IK: converges to the analytic solution, tracks lines, stays bounded."""

from __future__ import annotations

import numpy as np
import pytest
from planning_scene import Q_READY, TABLE_TOP, grasp_frame

from mobigrasp.errors import PlanningError
from mobigrasp.planning import (
    DLSConfig,
    dls_ik,
    dls_step,
    line_poses,
    pose_error,
    track_poses,
)


def test_dls_converges_to_the_analytic_branch(model) -> None:
    kin = model.kin
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        q[2] = rng.uniform(0.3, 2.5)
        q[4] = rng.uniform(0.3, 2.5)
        T = kin.fk(q)
        got, ok, _ = dls_ik(kin, T, q + rng.normal(0, 0.1, 6))
        assert ok
        np.testing.assert_allclose(kin.fk(got), T, atol=1e-9)
        np.testing.assert_allclose(got, kin.ik_closest(T, got), atol=1e-7)


def test_pose_error_is_zero_at_the_target_and_signed() -> None:
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    assert np.allclose(pose_error(T, T), 0.0)
    U = T.copy()
    U[:3, 3] += [0.01, 0.0, 0.0]
    np.testing.assert_allclose(pose_error(T, U), [0.01, 0, 0, 0, 0, 0], atol=1e-15)


def test_tracking_a_line_matches_the_analytic_path(model) -> None:
    kin = model.kin
    A = grasp_frame(
        np.array([0.0, 0.0, -1.0]),
        np.array([0.0, 1.0, 0.0]),
        np.array([0.85, 0.1, TABLE_TOP + 0.2]),
    )
    B = A.copy()
    B[:3, 3] -= [0.0, 0.0, 0.1]
    flange = model.flange_targets(line_poses(A, B, 0.01, 0.05), 0.06)
    q0 = kin.ik_closest(flange[0], Q_READY)
    q = track_poses(kin, flange, q0)
    np.testing.assert_allclose(kin.fk(q), flange, atol=1e-9)
    assert np.abs(np.diff(q, axis=0)).max() < 0.1


def test_dls_step_stays_bounded_at_a_singularity(model) -> None:
    kin = model.kin
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.0, 0.7])  # q5 = 0: wrist singular
    T = kin.fk(q)
    T[:3, 3] += [0.0, 0.0, 0.01]
    cfg = DLSConfig(max_step=10.0)
    dq = dls_step(kin, q, T, cfg)
    assert np.all(np.isfinite(dq)) and np.abs(dq).max() < 1.0


def test_tracking_refuses_an_unreachable_pose(model) -> None:
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 0.5]
    with pytest.raises(PlanningError, match="missed"):
        track_poses(model.kin, T[None], Q_READY, DLSConfig(max_iters=20))
