"""Stored grasps moved into the camera frame by an accepted pose estimate."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import PerceptionError
from mobigrasp.geometry import rows14_from_grasps
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.perception.pose import PoseEstimate

__all__ = ["grasp_matrix", "grasps_in_camera"]


def grasps_in_camera(grasps: GraspSet, estimate: PoseEstimate) -> GraspSet:
    """The object's grasps (``T_object_grasp``) as ``T_camera_grasp``, by the estimated pose.

    Raises PerceptionError for a rejected or missing estimate: a rejected pose is never used.
    """
    if not estimate.accepted or estimate.T_camera_object is None:
        raise PerceptionError(
            f"cannot move grasps with a pose that was not accepted ({estimate.reason})"
        )
    T = estimate.T_camera_object
    if grasps.frame != T.child:
        T = T.renamed(child=grasps.frame)
    return grasps.transformed(T)


def grasp_matrix(grasps_camera: GraspSet) -> NDArray[np.float64]:
    """The thesis' (N, 14) grasp matrix ``[r11 r12 r13 x r21 r22 r23 y r31 r32 r33 z width
    score]`` of grasps in the camera frame; score = physics success where validated, else the
    analytic quality."""
    score = np.where(
        np.isfinite(grasps_camera.sim_success), grasps_camera.sim_success, grasps_camera.quality
    )
    return rows14_from_grasps(grasps_camera.poses, grasps_camera.widths, score)
