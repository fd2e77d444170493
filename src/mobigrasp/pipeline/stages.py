"""The online pipeline's stages, each a function of plain inputs, so each can be swapped.

Order (composed by :mod:`mobigrasp.pipeline.run`): workspace crop -> segmentation ->
identification -> object cloud -> pose -> grasps in the camera frame -> robot pose from the
tags -> grasps in the base frame -> grasp choice (base placement when no grasp is reachable)
-> arm motion -> execution -> outcome. A stage that cannot give a usable result raises
:class:`PipelineStop`, and the robot does not move.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import MobigraspError
from mobigrasp.geometry import RigidTransform
from mobigrasp.grasping.gripper import ParallelJawGripper, rg6
from mobigrasp.localization import LocalizationConfig, RobotPose, TagLayout, localize
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import (
    Identification,
    PoseConfig,
    PoseEstimate,
    RGBDFrame,
    Segment,
    TabletopConfig,
    TabletopSegmenter,
    estimate_pose,
    identify,
    object_cloud,
    pose_preset,
)
from mobigrasp.pipeline.config import PipelineConfig
from mobigrasp.planning import (
    BasePlacementConfig,
    CartesianConfig,
    GraspChoiceConfig,
    PlanningModel,
    dora_planning_model,
)
from mobigrasp.planning.collision import Box
from mobigrasp.robot.specs import DoraSpec

__all__ = [
    "Detection",
    "PipelineStop",
    "constant_tcp_gripper",
    "crop_workspace",
    "detect_objects",
    "estimate_target_pose",
    "localize_robot",
    "placement_config",
    "planning_model_for",
    "pose_configs",
    "select_target",
]


class PipelineStop(MobigraspError):
    """A stage refused to go on; the robot has not moved. ``stage`` names the stage."""

    def __init__(self, stage: str, message: str) -> None:
        super().__init__(message)
        self.stage = stage


@dataclass(frozen=True)
class Detection:
    """One segment with its identity and its cloud (N, 3) [m], camera frame."""

    segment: Segment
    identity: Identification
    points: NDArray[np.float64]

    @property
    def label(self) -> str:
        return self.identity.label


def crop_workspace(
    frame: RGBDFrame,
    T_camera_world: RigidTransform,
    table: Box,
    *,
    margin: float = 0.05,
    height: float = 0.45,
) -> RGBDFrame:
    """The frame with depth kept only over the table top: inside the table's footprint grown by
    ``margin`` [m], from 3 cm below its top to ``height`` [m] above it (the thesis' pass-through
    crop). The segmenter then finds the table top as the support plane, not the floor."""
    cloud = frame.organized_cloud().reshape(-1, 3)  # float32, NaN without depth
    T_wc = T_camera_world.inverse().matrix
    T_tw = np.linalg.inv(table.T_frame_box)
    A = np.concatenate([(T_tw @ T_wc)[:2], T_wc[2:3]])  # rows: table-local x, y; world z
    q = cloud @ A[:, :3].T.astype(np.float32) + A[:, 3].astype(np.float32)  # (N, 3)
    h = table.half_extents
    top = table.top_z
    with np.errstate(invalid="ignore"):
        keep = (
            (np.abs(q[:, 0]) <= h[0] + margin)
            & (np.abs(q[:, 1]) <= h[1] + margin)
            & (q[:, 2] >= top - 0.03)
            & (q[:, 2] <= top + height)
        )
    depth = np.array(frame.depth, dtype=np.float32, copy=True)
    depth[~keep.reshape(depth.shape)] = np.nan
    return RGBDFrame(frame.rgb, depth, frame.intrinsics, frame.frame, frame.timestamp)


def detect_objects(
    frame: RGBDFrame,
    models: Sequence[ObjectModel],
    *,
    pose_config: PoseConfig,
    masks: Mapping[str, NDArray[np.bool_]] | None = None,
    min_area_hd720: int = 150,
) -> list[Detection]:
    """Segment (or take ground-truth ``masks``), cut each object's cloud and identify it.

    ``min_area_hd720``: smallest segment [px] at 1280x720, scaled with the image's pixel count
    (the thesis' medicine box covers about 400 px at HD720 from the default camera).
    """
    K = frame.intrinsics
    min_area = max(20, round(min_area_hd720 * K.width * K.height / (1280 * 720)))
    segmenter = TabletopSegmenter(TabletopConfig(min_area=min_area))
    if masks is None:
        segments = segmenter.segment(frame)
    else:
        plane = segmenter.support_plane(frame)
        segments = [Segment(m, 1.0, "object", plane=plane) for m in masks.values() if m.sum() > 50]
    out = []
    for seg in segments:
        try:
            pts = object_cloud(frame, seg.mask)
        except MobigraspError:
            continue
        ident = identify(pts, models, plane=seg.plane, pose_config=pose_config, frame=frame)
        out.append(Detection(seg.with_label(ident.label, ident.score), ident, pts))
    return out


def select_target(detections: Sequence[Detection], name: str, known: Sequence[str]) -> Detection:
    """The detection identified as ``name``; PipelineStop when ``name`` is not a known object
    or nothing was identified as it."""
    if name not in known:
        raise PipelineStop(
            "identification",
            f"unknown object {name!r}: it is not in the object "
            f"library; known objects: {', '.join(known) or 'none'}",
        )
    hits = [d for d in detections if d.label == name]
    if not hits:
        seen = ", ".join(f"{d.label} ({d.identity.score:.2f})" for d in detections) or "nothing"
        raise PipelineStop(
            "identification",
            f"no detection was identified as {name!r} (seen: "
            f"{seen}); known objects: {', '.join(known)}",
        )
    return max(hits, key=lambda d: d.identity.score)


def estimate_target_pose(
    model: ObjectModel,
    detection: Detection,
    frame: RGBDFrame,
    config: PoseConfig,
    identification_config: PoseConfig,
) -> PoseEstimate:
    """The target's pose with the pipeline's preset (identification's estimate reused when it
    was made with the same settings); PipelineStop when it is not accepted."""
    est = detection.identity.estimate
    if est is None or config != identification_config:
        est = estimate_pose(
            model, detection.points, plane=detection.segment.plane, config=config, frame=frame
        )
    if not est.accepted or est.T_camera_object is None:
        raise PipelineStop(
            "pose",
            f"pose of {model.name!r} rejected ({config.method} preset): "
            f"{est.reason}; the robot does not move",
        )
    return est


def localize_robot(
    frame: RGBDFrame,
    method: str,
    ground_truth: Callable[[], RigidTransform] | None = None,
    spec: DoraSpec | None = None,
) -> RobotPose:
    """``T_camera_base`` from the robot's tags (``default``/``thesis``; layout of ``spec``,
    default DORA's) or from the simulator (``ground_truth``); PipelineStop when the tags do not
    give a pose."""
    if method == "ground_truth":
        if ground_truth is None:
            raise PipelineStop("localization", "ground-truth localisation needs the simulator")
        return RobotPose(ground_truth(), (), 0.0, "ground_truth", False)
    try:
        layout = TagLayout.from_specs((spec or DoraSpec()).tags)
        return localize(frame, layout, config=LocalizationConfig(method=method))  # type: ignore[arg-type]
    except MobigraspError as e:
        raise PipelineStop(
            "localization", f"robot localisation rejected: {e}; the robot does not move"
        ) from e


def constant_tcp_gripper(
    tcp_offset: float, base: ParallelJawGripper | None = None
) -> ParallelJawGripper:
    """The gripper with a constant flange-to-grasp-centre distance ``tcp_offset`` [m] (the
    thesis' fixed TCP) instead of its width curve; stroke and geometry unchanged."""
    g = base or rg6()
    return dataclasses.replace(
        g, link_length=0.0, width_offset=0.0, fixed_depth=float(tcp_offset) - g.flange_to_palm
    )


def planning_model_for(config: PipelineConfig) -> PlanningModel:
    """DORA's planning model with the preset's TCP (width curve, or constant offset)."""
    if config.tcp_offset is None:
        return dora_planning_model()
    return dora_planning_model(gripper=constant_tcp_gripper(config.tcp_offset))


def placement_config(config: PipelineConfig) -> BasePlacementConfig:
    """Grasp choice and base placement settings for the preset."""
    cart = CartesianConfig(
        pregrasp_distance=config.pregrasp_distance,
        lift_height=config.lift_height,
        retreat_distance=config.retreat_distance,
    )
    grasp = GraspChoiceConfig(
        rule=config.grasp_rule, width_clearance=config.width_clearance, cartesian=cart
    )
    return BasePlacementConfig(grasp=grasp)


def pose_configs(config: PipelineConfig) -> tuple[PoseConfig, PoseConfig]:
    """(identification's pose settings, the target pose's settings)."""
    return pose_preset("default"), pose_preset(config.pose)
