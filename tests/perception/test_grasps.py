"""Grasps moved into the camera frame and the thesis' 14-column matrix."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mobigrasp.errors import PerceptionError
from mobigrasp.geometry import RigidTransform, grasps_from_rows14
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.perception import PoseEstimate, grasp_matrix, grasps_in_camera


def _grasps(n: int = 6, seed: int = 0) -> GraspSet:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = rng.uniform(-0.1, 0.1, (n, 3))
    sim = np.where(np.arange(n) % 2 == 0, rng.uniform(0, 1, n), np.nan)
    return GraspSet(T, rng.uniform(0.02, 0.1, n), rng.uniform(0, 1, n), sim, frame="object")


def _estimate(accepted: bool = True) -> PoseEstimate:
    T = RigidTransform.from_rt(
        Rotation.from_rotvec([0.3, -0.8, 1.1]).as_matrix(), [0.1, -0.2, 0.9], "camera", "cracker"
    )
    return PoseEstimate(T, 0.95, 0.002, accepted, "accepted" if accepted else "rejected: fitness")


def test_grasps_in_camera_are_a_matrix_product() -> None:
    g, est = _grasps(), _estimate()
    gc = grasps_in_camera(g, est)
    assert gc.frame == "camera" and len(gc) == len(g)
    for i in range(len(g)):
        assert np.allclose(gc.poses[i], est.T_camera_object.matrix @ g.poses[i])
    rows = grasp_matrix(gc)
    assert rows.shape == (len(g), 14)
    expect = np.einsum("ij,njk->nik", est.T_camera_object.matrix, g.poses)
    assert np.allclose(rows[:, :12], expect[:, :3, :].reshape(-1, 12))
    elementwise = (est.T_camera_object.matrix[None] * g.poses)[:, :3, :].reshape(-1, 12)
    assert not np.allclose(rows[:, :12], elementwise)
    # score: physics success where validated, analytic quality elsewhere; widths unchanged
    assert np.allclose(rows[::2, 13], g.sim_success[::2]) and np.allclose(
        rows[1::2, 13], g.quality[1::2]
    )
    assert np.allclose(rows[:, 12], g.widths)
    poses, widths, _ = grasps_from_rows14(rows)
    assert np.allclose(poses, gc.poses) and np.allclose(widths, gc.widths)


def test_rejected_pose_is_never_used() -> None:
    with pytest.raises(PerceptionError, match="not accepted"):
        grasps_in_camera(_grasps(), _estimate(accepted=False))
    none = PoseEstimate(None, 0.0, float("inf"), False, "only 3 view points")
    with pytest.raises(PerceptionError, match="only 3 view points"):
        grasps_in_camera(_grasps(), none)
