"""Pipeline configuration: one nested config per stage, and the named presets.

:class:`PipelineConfig` holds each stage's own config (the perception, localisation and
planning packages' config classes where they exist), so every setting of every stage can be set
from TOML (:func:`load_pipeline_config`) and nothing is copied between stages. Ranges are
checked whenever a config is made, in code or from TOML.

``thesis`` keeps the thesis' recipe runnable for comparison: its pose estimation (RANSAC on
FPFH + six ICP passes, :func:`mobigrasp.perception.pose_preset`), its grasp rule (the grasp
closest to the gripper, :mod:`mobigrasp.planning.grasp_choice`) and a constant TCP offset
(``tcp_offset``: the RG6's flange-to-fingertip distance with the fingers closed, 0.225 m) in
place of the RG6's width-dependent TCP. Everything else (segmentation, identification,
localisation, motion, execution) is shared, so the comparison isolates those three choices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from mobigrasp.config import (
    bounds,
    choices,
    from_mapping,
    merge_mappings,
    read_toml,
    validate,
)
from mobigrasp.errors import ConfigError
from mobigrasp.localization import LocalizationConfig
from mobigrasp.perception import IdentifyConfig, PoseConfig, TabletopConfig
from mobigrasp.pipeline.outcome import OutcomeConfig
from mobigrasp.pipeline.sensor_outcome import SensorOutcomeConfig
from mobigrasp.pipeline.wrist import WristStepConfig
from mobigrasp.planning import BasePlacementConfig, GraspChoiceConfig

__all__ = [
    "PRESETS",
    "THESIS_TCP",
    "CropConfig",
    "IdentificationConfig",
    "LocalizationStageConfig",
    "PipelineConfig",
    "SegmentationConfig",
    "load_pipeline_config",
    "pipeline_preset",
]

#: The RG6's flange-to-fingertip-centre distance with the fingers closed [m] (rg6().tcp_depth(0)).
THESIS_TCP = 0.225


@dataclass(frozen=True)
class CropConfig:
    """The workspace crop: depth kept over the table top only.

    Attributes:
        margin: [m] the table's footprint grown by this much.
        height: [m] the crop reaches this high above the table top.
    """

    margin: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    height: float = field(default=0.45, metadata=bounds(0.05, 3.0))

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class SegmentationConfig:
    """The segmentation stage.

    Attributes:
        method: ``tabletop`` (our unsupervised segmenter on the workspace crop) or
            ``ground_truth`` (the simulator's masks through the cell's Observer; diagnosis only).
        min_area_hd720: [px] smallest object segment at 1280x720, scaled with the frame's pixel
            count (the thesis' medicine box covers about 400 px at HD720 from the default
            camera); it replaces ``tabletop.min_area``.
        tabletop: the tabletop segmenter's own settings.
    """

    method: Literal["tabletop", "ground_truth"] = field(
        default="tabletop", metadata=choices("tabletop", "ground_truth")
    )
    min_area_hd720: int = field(default=150, metadata=bounds(1, 10**7))
    tabletop: TabletopConfig = field(default_factory=TabletopConfig)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class IdentificationConfig:
    """The identification stage: the size cue's settings and the pose settings each candidate
    model is registered with (``pose.method`` is the preset, ``default`` or ``thesis``)."""

    identify: IdentifyConfig = field(default_factory=IdentifyConfig)
    pose: PoseConfig = field(default_factory=PoseConfig)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class LocalizationStageConfig:
    """The localisation stage.

    Attributes:
        source: ``cell`` (the cell's own localisation: its AprilTags, or the fixed base pose
            its file gives) or ``ground_truth`` (the simulator's, through the Observer).
        tags: the tag localisation's settings (``method`` ``default`` or ``thesis``).
    """

    source: Literal["cell", "ground_truth"] = field(
        default="cell", metadata=choices("cell", "ground_truth")
    )
    tags: LocalizationConfig = field(default_factory=LocalizationConfig)

    def __post_init__(self) -> None:
        validate(self)


def _default_motion() -> BasePlacementConfig:
    # the approach opens 2 cm beyond the object (1 cm per side; planning's own default is 1 cm)
    return BasePlacementConfig(grasp=GraspChoiceConfig(width_clearance=0.02))


@dataclass(frozen=True)
class PipelineConfig:
    """The online pipeline's stages and settings (build the named ones with
    :func:`pipeline_preset`, or from TOML with :func:`load_pipeline_config`): each stage's own
    config nested, the execution's settings (force, hold, base tolerance, retries) its own.

    Attributes:
        name: preset name, for reports.
        crop: the workspace crop.
        segmentation: the segmentation stage.
        identification: the identification stage (its own pose preset).
        pose: the target's pose estimation (``method`` ``default`` or ``thesis``).
        localization: the robot's localisation.
        motion: grasp choice (``motion.grasp``: rule, width clearance, the straight-line
            approach, lift and retreat in ``motion.grasp.cartesian``) and base placement.
        tcp_offset: [m] constant flange-to-grasp-centre distance; None: the RG6 width curve.
        grip_force: [N] closing force under ``grip_force_rule = "fixed"``.
        grip_force_rule: ``weight`` (default): the force that holds the library model's mass
            ``grip_safety`` times over at its friction, within the gripper's range
            (:func:`~mobigrasp.grasping.gripper.grip_force_for`: 25 N for most table-top
            objects); ``fixed``: ``grip_force``. A softer close turns light and curved
            objects less (bench/closing.py).
        grip_safety: the weight rule's factor over the object's weight.
        hold_time: [s] the lifted object is held still this long.
        base_tolerance: (position [m], heading [rad]) the base must reach its goal within.
        max_base_moves: at most this many base moves before giving up.
        max_replans: grasps dropped (and the choice re-run) when planning finds no
            collision-free transfer to the chosen grasp's pre-grasp.
        outcome: the ground-truth outcome's thresholds (an Observer's judgement).
        sensor_outcome: the thresholds of the outcome judged from the robot's sensors.
        wrist: the look-then-grasp step with the wrist camera (off by default).
    """

    name: str = "default"
    crop: CropConfig = field(default_factory=CropConfig)
    segmentation: SegmentationConfig = field(default_factory=SegmentationConfig)
    identification: IdentificationConfig = field(default_factory=IdentificationConfig)
    pose: PoseConfig = field(default_factory=PoseConfig)
    localization: LocalizationStageConfig = field(default_factory=LocalizationStageConfig)
    motion: BasePlacementConfig = field(default_factory=_default_motion)
    tcp_offset: float | None = None
    grip_force: float = field(default=60.0, metadata=bounds(1.0, 500.0))
    grip_force_rule: Literal["fixed", "weight"] = field(
        default="weight", metadata=choices("fixed", "weight")
    )
    grip_safety: float = field(default=4.0, metadata=bounds(1.0, 100.0))
    hold_time: float = field(default=2.0, metadata=bounds(0.0, 60.0))
    base_tolerance: tuple[float, float] = (0.005, 0.005)
    max_base_moves: int = field(default=2, metadata=bounds(0, 10))
    max_replans: int = field(default=4, metadata=bounds(0, 100))
    outcome: OutcomeConfig = field(default_factory=OutcomeConfig)
    sensor_outcome: SensorOutcomeConfig = field(default_factory=SensorOutcomeConfig)
    wrist: WristStepConfig = field(default_factory=WristStepConfig)

    def __post_init__(self) -> None:
        validate(self)
        if self.tcp_offset is not None and not 0.05 <= self.tcp_offset <= 0.5:
            raise ConfigError(
                f"PipelineConfig.tcp_offset = {self.tcp_offset} m is outside "
                "[0.05, 0.5] m (or None for the width curve)"
            )
        if len(self.base_tolerance) != 2 or min(self.base_tolerance) <= 0:
            raise ConfigError(
                f"PipelineConfig.base_tolerance = {self.base_tolerance!r}; need (position [m], "
                "heading [rad]), both > 0"
            )

    @property
    def lift_height(self) -> float:
        """[m] the commanded lift (``motion.grasp.cartesian.lift_height``)."""
        return self.motion.grasp.cartesian.lift_height


PRESETS: dict[str, dict[str, Any]] = {
    "default": {"name": "default"},
    "thesis": {
        "name": "thesis",
        "pose": {"method": "thesis"},
        "motion": {"grasp": {"rule": "closest"}},
        "tcp_offset": THESIS_TCP,
        "grip_force_rule": "fixed",
    },
}


def pipeline_preset(name: str, **overrides: Any) -> PipelineConfig:
    """The named preset (``default`` or ``thesis``) with optional checked overrides; nested
    overrides are tables merged key by key (``motion={"grasp": {"rule": "closest"}}``)."""
    if name not in PRESETS:
        raise ConfigError(f"unknown pipeline preset {name!r}; choose {' or '.join(PRESETS)}")
    return from_mapping(PipelineConfig, merge_mappings(PRESETS[name], overrides))


def load_pipeline_config(path: str | Path, preset: str | None = None) -> PipelineConfig:
    """A PipelineConfig from a TOML file: an optional top-level ``preset = "thesis"`` (else
    ``preset``, else ``default``) with the file's tables laid over it (``[pose]``,
    ``[motion.grasp.cartesian]``, ...)."""
    data = read_toml(path, "pipeline config")
    name = data.pop("preset", preset or "default")
    return pipeline_preset(str(name), **data)
