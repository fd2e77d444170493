"""Kinematics and IK, grasp choice, base placement, Cartesian paths, timing, collision checks."""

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

__all__ = [
    "ArmKinematics",
    "BasePath",
    "BasePlacementConfig",
    "BaseSegment",
    "EnergyModel",
    "MotionPlan",
    "arm_energy",
    "base_energy",
    "candidate_base_poses",
    "gravity_torques",
    "plan_base_path",
    "plan_motion",
    "rect_overlap",
    "Box",
    "CartesianConfig",
    "CollisionConfig",
    "GraspChoice",
    "GraspChoiceConfig",
    "GraspPath",
    "GraspRecord",
    "JointTrajectory",
    "PlanningModel",
    "Scene",
    "check_configurations",
    "check_hand_poses",
    "choose_grasp",
    "concatenate",
    "dora_planning_model",
    "explain_lines",
    "follow_line",
    "hand_boxes",
    "line_poses",
    "plan_grasp_path",
    "pregrasp_pose",
    "robot_body_box",
    "time_joint_move",
    "time_path",
    "ur10_kinematics",
    "wrap_to_pi",
]
