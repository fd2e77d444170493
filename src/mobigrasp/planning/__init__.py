"""Kinematics and IK, grasp choice, base placement, Cartesian paths, timing, collision checks."""

from mobigrasp.planning.arm_motion import (
    ArmMotionConfig,
    arm_motion_energy,
    arm_trajectory,
    plan_transfer,
    transfer_to_pregrasp,
)
from mobigrasp.planning.base_path import BasePath, BaseSegment, plan_base_path, rect_overlap
from mobigrasp.planning.base_placement import (
    BasePlacementConfig,
    MotionPlan,
    candidate_base_poses,
    plan_motion,
)
from mobigrasp.planning.cartesian import (
    CartesianConfig,
    GraspPath,
    follow_line,
    line_poses,
    plan_grasp_path,
    pregrasp_pose,
)
from mobigrasp.planning.collision import (
    Box,
    CollisionConfig,
    Scene,
    check_configurations,
    check_hand_poses,
    hand_boxes,
    robot_body_box,
    segment_box_distance,
)
from mobigrasp.planning.energy import EnergyModel, arm_energy, base_energy, gravity_torques
from mobigrasp.planning.grasp_choice import (
    GraspChoice,
    GraspChoiceConfig,
    GraspRecord,
    choose_grasp,
    explain_lines,
)
from mobigrasp.planning.kinematics import ArmKinematics, ur10_kinematics, wrap_to_pi
from mobigrasp.planning.model import PlanningModel, dora_planning_model
from mobigrasp.planning.timing import JointTrajectory, concatenate, time_joint_move, time_path
from mobigrasp.planning.tracking import DLSConfig, dls_ik, dls_step, pose_error, track_poses

__all__ = [
    "ArmKinematics",
    "ArmMotionConfig",
    "BasePath",
    "BasePlacementConfig",
    "BaseSegment",
    "Box",
    "CartesianConfig",
    "CollisionConfig",
    "DLSConfig",
    "EnergyModel",
    "GraspChoice",
    "GraspChoiceConfig",
    "GraspPath",
    "GraspRecord",
    "JointTrajectory",
    "MotionPlan",
    "PlanningModel",
    "Scene",
    "arm_energy",
    "arm_motion_energy",
    "arm_trajectory",
    "base_energy",
    "candidate_base_poses",
    "check_configurations",
    "check_hand_poses",
    "choose_grasp",
    "concatenate",
    "dls_ik",
    "dls_step",
    "dora_planning_model",
    "explain_lines",
    "follow_line",
    "gravity_torques",
    "hand_boxes",
    "line_poses",
    "plan_base_path",
    "plan_grasp_path",
    "plan_motion",
    "plan_transfer",
    "pose_error",
    "pregrasp_pose",
    "rect_overlap",
    "robot_body_box",
    "segment_box_distance",
    "time_joint_move",
    "time_path",
    "track_poses",
    "transfer_to_pregrasp",
    "ur10_kinematics",
    "wrap_to_pi",
]
