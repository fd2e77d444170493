"""One call from an RGB-D frame to the robot pose, and DORA's tag layout."""

from __future__ import annotations

from typing import Any

from mobigrasp.localization.base_pose import LocalizationConfig, RobotPose, estimate_base_pose
from mobigrasp.localization.layout import TagLayout, detect_tags

__all__ = ["dora_layout", "localize"]


def dora_layout(spec: Any | None = None) -> TagLayout:
    """DORA's three tags (``mobigrasp.robot.specs.DoraSpec().tags``) as a TagLayout."""
    from mobigrasp.robot.specs import DoraSpec

    return TagLayout.from_specs((spec or DoraSpec()).tags)


def localize(
    frame: Any, layout: TagLayout, *, config: LocalizationConfig | None = None, nthreads: int = 2
) -> RobotPose:
    """Detect the layout's tags in ``frame`` (an RGBDFrame) and solve ``T_camera_base``."""
    dets = detect_tags(frame.rgb, nthreads=nthreads)
    return estimate_base_pose(
        dets, layout, frame.intrinsics, depth=frame.depth, config=config, camera_frame=frame.frame
    )
