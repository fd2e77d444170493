"""Pipeline configuration and its named presets: ``default`` (ours) and ``thesis``.

``thesis`` keeps the thesis' recipe runnable for comparison: its pose estimation (RANSAC on
FPFH + six ICP passes, :func:`mobigrasp.perception.pose_preset`), its grasp rule (the grasp
closest to the gripper, :mod:`mobigrasp.planning.grasp_choice`) and a constant TCP offset
(``tcp_offset``: the RG6's flange-to-fingertip distance with the fingers closed, 0.225 m) in
place of the RG6's width-dependent TCP. Everything else (segmentation, identification,
localisation, motion, execution) is shared, so the comparison isolates those three choices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from mobigrasp.config import bounds, choices, from_mapping
from mobigrasp.errors import ConfigError
from mobigrasp.pipeline.outcome import OutcomeConfig

__all__ = ["PRESETS", "PipelineConfig", "pipeline_preset"]

#: The RG6's flange-to-fingertip-centre distance with the fingers closed [m] (rg6().tcp_depth(0)).
THESIS_TCP = 0.225


@dataclass(frozen=True)
class PipelineConfig:
    """The online pipeline's stages and settings (build the named ones with
    :func:`pipeline_preset`).

    Attributes:
        name: preset name, for reports.
        segmentation: ``tabletop`` (our unsupervised segmenter on the workspace crop) or
            ``ground_truth`` (the simulator's masks, for diagnosis only).
        localization: tag method ``default`` / ``thesis``, or ``ground_truth`` (sim only).
        pose: pose-estimation preset, ``default`` or ``thesis``.
        grasp_rule: ``cost`` (ours) or ``closest`` (thesis).
        tcp_offset: [m] constant flange-to-grasp-centre distance; None: the RG6 width curve.
        width_clearance: [m] opening beyond the object's width for the approach.
        grip_force: [N] closing force.
        pregrasp_distance, lift_height, retreat_distance: [m] of the straight-line motions.
        hold_time: [s] the lifted object is held still this long.
        workspace_margin: [m] the crop around the table top kept for segmentation.
        workspace_height: [m] the crop reaches this high above the table top.
        min_segment_area: [px] smallest object segment at 1280x720 (scaled with resolution).
        base_tolerance: (position [m], heading [rad]) the base must reach its goal within.
        max_base_moves: at most this many base moves before giving up.
        max_replans: grasps dropped (and the choice re-run) when planning finds no
            collision-free transfer to the chosen grasp's pre-grasp.
        outcome: the outcome-class thresholds.
    """

    name: str = "default"
    segmentation: Literal["tabletop", "ground_truth"] = field(
        default="tabletop", metadata=choices("tabletop", "ground_truth")
    )
    localization: Literal["default", "thesis", "ground_truth"] = field(
        default="default", metadata=choices("default", "thesis", "ground_truth")
    )
    pose: Literal["default", "thesis"] = field(
        default="default", metadata=choices("default", "thesis")
    )
    grasp_rule: Literal["cost", "closest"] = field(
        default="cost", metadata=choices("cost", "closest")
    )
    tcp_offset: float | None = None
    width_clearance: float = field(default=0.02, metadata=bounds(0.0, 0.1))
    grip_force: float = field(default=60.0, metadata=bounds(1.0, 500.0))
    pregrasp_distance: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    lift_height: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    retreat_distance: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    hold_time: float = field(default=2.0, metadata=bounds(0.0, 60.0))
    workspace_margin: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    workspace_height: float = field(default=0.45, metadata=bounds(0.05, 3.0))
    min_segment_area: int = field(default=150, metadata=bounds(1, 10**7))
    base_tolerance: tuple[float, float] = (0.005, 0.005)
    max_base_moves: int = field(default=2, metadata=bounds(0, 10))
    max_replans: int = field(default=4, metadata=bounds(0, 100))
    outcome: OutcomeConfig = field(default_factory=OutcomeConfig)

    def __post_init__(self) -> None:
        if self.tcp_offset is not None and not 0.05 <= self.tcp_offset <= 0.5:
            raise ConfigError(
                f"PipelineConfig.tcp_offset = {self.tcp_offset} m is outside "
                "[0.05, 0.5] m (or None for the width curve)"
            )
        if (
            abs(self.outcome.lift_height - self.lift_height) > 1e-12
            or abs(self.outcome.hold_time - self.hold_time) > 1e-12
        ):
            object.__setattr__(
                self,
                "outcome",
                from_mapping(
                    OutcomeConfig,
                    {
                        **self.outcome.__dict__,
                        "lift_height": self.lift_height,
                        "hold_time": self.hold_time,
                    },
                ),
            )


PRESETS: dict[str, dict[str, Any]] = {
    "default": {"name": "default"},
    "thesis": {
        "name": "thesis",
        "pose": "thesis",
        "grasp_rule": "closest",
        "tcp_offset": THESIS_TCP,
    },
}


def pipeline_preset(name: str, **overrides: Any) -> PipelineConfig:
    """The named preset (``default`` or ``thesis``) with optional checked overrides."""
    if name not in PRESETS:
        raise ConfigError(f"unknown pipeline preset {name!r}; choose {' or '.join(PRESETS)}")
    return from_mapping(PipelineConfig, dict(PRESETS[name]), **overrides)
