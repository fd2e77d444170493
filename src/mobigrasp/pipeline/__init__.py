"""The online pipeline: frame -> objects -> pose -> grasps -> robot pose -> grasp choice ->
whole-body motion -> execution -> outcome, each stage swappable and timed (docs/pipeline.md)."""

from mobigrasp.pipeline.config import PRESETS, THESIS_TCP, PipelineConfig, pipeline_preset
from mobigrasp.pipeline.frames import ARM_LINKS, RunFrames, planar_from_transform
from mobigrasp.pipeline.library import (
    build_object,
    ensure_objects,
    ensure_ycb,
    load_objects,
)
from mobigrasp.pipeline.outcome import (
    OUTCOME_LABELS,
    GraspOutcome,
    OutcomeConfig,
    PoseTrace,
    classify_outcome,
    failed_before_lift,
)
from mobigrasp.pipeline.result import GraspResult, StageRecord, StageTimer
from mobigrasp.pipeline.run import run_grasp
from mobigrasp.pipeline.sim_env import SafetyCounts, SimEnvironment
from mobigrasp.pipeline.stages import (
    Detection,
    PipelineStop,
    constant_tcp_gripper,
    crop_workspace,
    detect_objects,
    estimate_target_pose,
    localize_robot,
    placement_config,
    planning_model_for,
    pose_configs,
    select_target,
)

__all__ = [
    "ARM_LINKS",
    "OUTCOME_LABELS",
    "PRESETS",
    "THESIS_TCP",
    "Detection",
    "GraspOutcome",
    "GraspResult",
    "OutcomeConfig",
    "PipelineConfig",
    "PipelineStop",
    "PoseTrace",
    "RunFrames",
    "SafetyCounts",
    "SimEnvironment",
    "StageRecord",
    "StageTimer",
    "build_object",
    "classify_outcome",
    "constant_tcp_gripper",
    "crop_workspace",
    "detect_objects",
    "ensure_objects",
    "ensure_ycb",
    "estimate_target_pose",
    "failed_before_lift",
    "load_objects",
    "localize_robot",
    "pipeline_preset",
    "placement_config",
    "planar_from_transform",
    "planning_model_for",
    "pose_configs",
    "run_grasp",
    "select_target",
]
