"""Gripper models, grasp generation on complete object models and on partial camera clouds,
and grasp sets.

Grasp frame (one definition, :mod:`mobigrasp.grasping.gripper`): origin at the grasp centre
between the fingertip pads, x approach, y closing, z = x cross y. See docs/grasping.md.
"""

from mobigrasp.grasping.generate import generate_grasps, generate_grasps_many, working_cloud
from mobigrasp.grasping.gpd_format import (
    GpdHands,
    gpd_rows_from_grasps,
    grasp_set_from_rows14,
    grasps_from_gpd,
    grasps_from_gpd_rows,
    rows14_from_grasp_set,
    to_gpd,
)
from mobigrasp.grasping.grasp_config import GraspConfig
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.grasping.gripper import (
    GRIPPERS,
    HandGeometry,
    ParallelJawGripper,
    get_gripper,
    gpd_hand,
    rg6,
)
from mobigrasp.grasping.hand_search import HandEvaluation, evaluate_hands
from mobigrasp.grasping.local_frames import hand_rotations, local_frames, voxel_cloud
from mobigrasp.grasping.nms import grasp_distances, non_maximum_suppression
from mobigrasp.grasping.partial import (
    PartialCloudError,
    PartialGraspConfig,
    PartialSearch,
    TooFewPointsError,
    estimate_normals,
    partial_grasps,
    search_partial,
    unseen_volume,
)

__all__ = [
    "GRIPPERS",
    "GpdHands",
    "GraspConfig",
    "GraspSet",
    "HandEvaluation",
    "HandGeometry",
    "ParallelJawGripper",
    "PartialCloudError",
    "PartialGraspConfig",
    "PartialSearch",
    "TooFewPointsError",
    "estimate_normals",
    "evaluate_hands",
    "generate_grasps",
    "generate_grasps_many",
    "get_gripper",
    "gpd_hand",
    "gpd_rows_from_grasps",
    "grasp_distances",
    "grasp_set_from_rows14",
    "grasps_from_gpd",
    "grasps_from_gpd_rows",
    "hand_rotations",
    "local_frames",
    "non_maximum_suppression",
    "partial_grasps",
    "rg6",
    "rows14_from_grasp_set",
    "search_partial",
    "to_gpd",
    "unseen_volume",
    "voxel_cloud",
    "working_cloud",
]
