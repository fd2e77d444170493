"""The Robot protocol and DORA's specifications (UR10, MiR200, tags)."""

from mobigrasp.robot.protocol import Robot, RobotState, planar_pose_matrix
from mobigrasp.robot.specs import (
    TAG_FROM_PUPIL,
    DoraSpec,
    MiR200Spec,
    TagSpec,
    UR10Spec,
    dh_transform,
    ur10_fk,
    ur10_link_frames,
)

__all__ = [
    "TAG_FROM_PUPIL",
    "DoraSpec",
    "MiR200Spec",
    "Robot",
    "RobotState",
    "TagSpec",
    "UR10Spec",
    "dh_transform",
    "planar_pose_matrix",
    "ur10_fk",
    "ur10_link_frames",
]
