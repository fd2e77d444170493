"""Pictures of a run: the camera view, the perception overlay, the approach and the held object."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mobigrasp.objects.model import ObjectModel
from mobigrasp.pipeline.result import GraspResult
from mobigrasp.pipeline.sim_env import SimEnvironment

__all__ = ["overlay_image", "write_demo_images", "write_png"]


def write_png(path: Path, rgb: NDArray[np.uint8]) -> Path:
    """Write an RGB (H, W, 3) uint8 image as PNG."""
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
    return path


def overlay_image(result: GraspResult, models: Mapping[str, ObjectModel]) -> NDArray[np.uint8]:
    """The camera frame with each detection's mask and identity, the posed model points of
    identified objects and the chosen grasp (a two-finger fork at its opening)."""
    from mobigrasp.perception import draw_overlay

    if result.frame is None:
        raise ValueError("the run has no camera frame")
    segs = []
    pts: list[NDArray[np.float64] | None] = []
    for det in result.detection_list:
        segs.append(det.segment)
        est = det.identity.estimate
        if det.label == result.target and result.pose is not None:
            est = result.pose
        if est is not None and est.T_camera_object is not None and det.label in models:
            pts.append(est.T_camera_object.transform_points(models[det.label].points))
        else:
            pts.append(None)
    grasps = [] if result.chosen_grasp is None else [np.asarray(result.chosen_grasp)]
    widths = [result.chosen_width + 0.01] if grasps else []
    return draw_overlay(
        result.frame, segs, None, model_points=pts, grasps=grasps, grasp_width=widths
    )


def write_demo_images(
    result: GraspResult,
    models: Mapping[str, ObjectModel],
    out: Path,
    env: SimEnvironment | None = None,
) -> list[Path]:
    """camera.png, overlay.png, approach.png and held.png (those the run got to) in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if result.frame is not None:
        files.append(write_png(out / "camera.png", np.asarray(result.frame.rgb)))
        files.append(write_png(out / "overlay.png", overlay_image(result, models)))
    for name in ("approach", "held"):
        if name in result.views:
            files.append(write_png(out / f"{name}.png", result.views[name]))
    if env is not None:
        files.append(write_png(out / "scene_after.png", env.world.render_overview(960, 540)))
    return files
