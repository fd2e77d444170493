"""The pipeline's stage for an object identification calls ``unknown``: grasps from its cloud.

``run_grasp(cell, "unknown", ...)`` picks the largest detection identified as unknown
(:func:`select_unknown`), and an :class:`UnknownGrasper` part turns it into grasps in the camera
frame and the target's volume for the arm's transfer. There is no model and no pose. The
default part, :class:`PartialCloudGrasper`, searches the detection's observed cloud, completed
by a mirror plane the depth image agrees with, with the space behind it counted as occupied up
to the completed back (:func:`mobigrasp.grasping.search_partial`). ``run_grasp`` hands the part
the detection and the frame it came from, whose measured depth the completion is tested
against. Planning,
the safety checks, execution and the outcome's classes are those of a known object.

What only a simulator knows (which of its objects the detection is, to judge the outcome from
the ground truth) comes from the cell's Observer (:func:`truth_name`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from mobigrasp.geometry import RigidTransform
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.grasping.gripper import ParallelJawGripper
from mobigrasp.grasping.partial import DepthView, PartialGraspConfig, search_partial
from mobigrasp.perception import Detection, RGBDFrame
from mobigrasp.pipeline.cell import Observer
from mobigrasp.pipeline.stages import PipelineStop
from mobigrasp.planning.collision import Box

__all__ = [
    "UNKNOWN",
    "PartialCloudGrasper",
    "UnknownGrasper",
    "UnknownTarget",
    "select_unknown",
    "support_plane",
    "truth_name",
]

#: The target name that asks for the largest object identification does not know.
UNKNOWN = "unknown"


@dataclass(frozen=True)
class UnknownTarget:
    """Grasps of an unknown object and its volume, both in the camera frame.

    Attributes:
        grasps: GraspSet in the camera frame (the frame the detection's cloud is in).
        points: (K, 3) [m] the target's volume as points (what was seen and what may lie
            behind it): an obstacle for the arm's transfer to the pre-grasp.
        detail: one line for the stage record.
    """

    grasps: GraspSet
    points: NDArray[np.float64]
    detail: str = ""


class UnknownGrasper(Protocol):
    """Grasps of one unknown detection (a swappable part of :func:`run_grasp`)."""

    def grasps(
        self,
        detection: Detection,
        camera_frame: str,
        plane: tuple[NDArray[np.float64], float],
        gripper: ParallelJawGripper,
        frame: RGBDFrame,
    ) -> UnknownTarget:
        """The grasps (frame ``camera_frame``) of ``detection`` standing on ``plane``
        ``(normal (3,), offset)`` in the camera frame, for ``gripper``; ``frame``: the camera
        frame the detection was segmented from."""
        ...


def depth_view(frame: RGBDFrame) -> DepthView:
    """The frame's depth (H, W) [m] and pinhole as a :class:`DepthView` (camera frame)."""
    k = frame.intrinsics
    return DepthView(np.asarray(frame.depth, dtype=float), k.fx, k.fy, k.cx, k.cy)


@dataclass(frozen=True)
class PartialCloudGrasper:
    """The default part: the hand search on the detection's partial cloud, the camera at the
    camera frame's origin (:func:`~mobigrasp.grasping.search_partial`), the completion tested
    against the frame's measured depth."""

    config: PartialGraspConfig = field(default_factory=PartialGraspConfig)
    seed: int = 0

    def grasps(
        self,
        detection: Detection,
        camera_frame: str,
        plane: tuple[NDArray[np.float64], float],
        gripper: ParallelJawGripper,
        frame: RGBDFrame,
    ) -> UnknownTarget:
        found = search_partial(
            detection.points,
            plane,
            camera_origin=np.zeros(3),
            gripper=gripper,
            config=self.config,
            seed=self.seed,
            frame=camera_frame,
            view=depth_view(frame),
        )
        c = found.completion
        mirrored = np.zeros((0, 3)) if c is None else c.points
        volume = np.concatenate([found.points, mirrored, found.unseen])
        done = (
            "no completion"
            if c is None
            else f"{len(c.points)} mirrored (plane {c.angle_deg:.0f} deg, "
            f"{1000 * c.depth:.0f} mm behind, {100 * c.violation:.1f} % seen)"
        )
        return UnknownTarget(
            found.grasps,
            volume,
            f"{len(found.grasps)} grasps from {len(found.points)} observed voxels, {done} and "
            f"{len(found.unseen)} unseen samples in {found.seconds:.2f} s",
        )


def select_unknown(detections: Sequence[Detection]) -> Detection:
    """The largest detection (by mask area) identified as ``unknown``; PipelineStop listing
    what was seen when there is none."""
    hits = [d for d in detections if d.label == UNKNOWN and len(d.points)]
    if not hits:
        seen = ", ".join(f"{d.label} ({d.score:.2f})" for d in detections) or "nothing"
        raise PipelineStop(
            "identification",
            f"no detection was identified as unknown (seen: {seen}); every object in view is "
            "a library object, or too small to give a cloud",
        )
    return max(hits, key=lambda d: int(np.count_nonzero(d.segment.mask)))


def support_plane(
    detection: Detection, T_camera_world: RigidTransform, table: Box
) -> tuple[NDArray[np.float64], float]:
    """The plane the detection stands on, ``(normal (3,), offset)`` in the camera frame: the
    segmenter's fit where it made one, else the cell's table top."""
    plane = detection.segment.plane
    if plane is not None:
        return plane.n, float(plane.offset)
    n = T_camera_world.matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
    on_top = T_camera_world.transform_points(np.array([[0.0, 0.0, table.top_z]]))[0]
    return n, -float(n @ on_top)


def truth_name(observer: Observer | None, detection: Detection) -> str | None:
    """The Observer's object whose true mask overlaps the detection's mask most (None without
    an Observer, or when none overlaps): whose ground truth judges the outcome."""
    if observer is None:
        return None
    mask = np.asarray(detection.segment.mask)
    best, overlap = None, 0
    for name, true in observer.true_masks().items():
        if np.shape(true) != mask.shape:
            continue
        n = int(np.count_nonzero(mask & np.asarray(true)))
        if n > overlap:
            best, overlap = name, n
    return best
