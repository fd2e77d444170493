"""Robot localisation: the pose of the robot base in the camera frame from its AprilTags."""

from mobigrasp.localization.base_pose import LocalizationConfig, RobotPose, estimate_base_pose
from mobigrasp.localization.layout import DETECTOR_CORNERS, TagDetection, TagLayout, detect_tags
from mobigrasp.localization.localize import localize

__all__ = [
    "DETECTOR_CORNERS",
    "LocalizationConfig",
    "RobotPose",
    "TagDetection",
    "TagLayout",
    "detect_tags",
    "estimate_base_pose",
    "localize",
]
