"""GraspConfig: the parameters of grasp generation on a complete object model.

Defaults follow GPD where GPD has the same knob (8 hand orientations about the hand axis, a
friction cone check on the contact normals) and were sized so a table-top object of the thesis
gets a few hundred RG6 grasps in a few seconds on two cores (see bench/grasp_generation.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mobigrasp.config import bounds

__all__ = ["GraspConfig"]


@dataclass(frozen=True, kw_only=True)
class GraspConfig:
    """Grasp generation parameters (SI units). Load from TOML with ``from_mapping``.

    Attributes:
        num_samples: surface points the hand search is seeded from.
        num_orientations: hand rotations about the local hand axis, in [-90, 90) deg (GPD: 8).
        num_closing: closing planes per seed: rotations of the local frame about the surface
            normal in [0, 180) deg (the first one is the curvature frame).
        num_depths: centre depths tried along the approach, ``depth_step`` apart, starting one
            step below the seed point; the grasp keeps every depth that passes, NMS decides.
        depth_step: [m] spacing of those depths.
        shallow_depth: [m] one more depth, this far below the seed point (0: none): a
            top-down grasp on an object lower than the pads (a 2 cm tool) has its centre
            less than a step below the top, or its fingertips would reach the table.
        friction: Coulomb coefficient of the antipodal check; friction cone half-angle
            ``atan(friction)``.
        clearance: [m] the fingers open to the object width plus this (must fit the stroke).
        collision_margin: [m] the finger and palm boxes are grown by this for the collision
            test (the voxel-averaged cloud lies up to about a millimetre off curved surfaces).
        min_points: surface points in the closing region (between the pads) at the least.
        contact_tolerance: [m] points within this of the outermost point on each side form the
            contact patch the pad touches.
        antipodal_share: share of each contact patch whose own normals must lie in the friction
            cone (GPD counts antipodal points; this keeps the pads off edges and corners).
        voxel_size: [m] the cloud is averaged on a voxel grid of this size first.
        frame_radius: [m] neighbourhood of the local reference frame (normal covariance).
        num_perturbations: perturbed closings per grasp for the quality score.
        perturb_rotation: [rad] standard deviation of the closing-direction tilt.
        perturb_translation: [m] standard deviation of the hand position error along the
            approach and the hand axis (contacts pushed off the pads are lost).
        perturb_friction: relative friction loss: the coefficient is drawn from
            ``friction * U(1 - perturb_friction, 1)``.
        num_selected: grasps kept after non-maximum suppression (the thesis' ``num_selected``).
        nms_translation: [m] two grasps closer than this in position ...
        nms_rotation: [rad] ... and this in orientation (up to the 180 deg flip about the
            approach) are the same grasp; the better one is kept.
        min_object_width: [m] no grasp holds less than this between the pads. The RG6's pads
            are parallel and 8.4 mm apart with the links straight (theta = 0); the datasheet's
            0 mm closes them past that, onto each other, with no room to squeeze an object.
        rest_grasps: [count] for each of the model's resting poses on a table (at least
            ``rest_min_prob`` likely), at least this many of the kept grasps (where that many
            exist) are usable with the object resting so: every box of the open hand
            ``table_clearance`` above the table and the approach not steeper upwards than
            ``rest_max_approach_z``. 0 keeps the best ``num_selected`` by quality alone,
            which for a flat object are mostly grasps across its height that a table makes
            impossible (docs/grasping.md).
        rest_min_prob: resting poses less likely than this get no share.
        rest_seeds: for each such resting pose, this many upward-facing cloud points seed
            hands straight down (besides the ``num_samples`` seeds' own frames), with
            ``rest_closing`` closing directions each: the top-down grasps a flat object needs.
        table_clearance: [m] see ``rest_grasps``; above the planner's 3 mm table clearance.
        rest_max_approach_z: see ``rest_grasps``; the planner's limit (GraspChoiceConfig).
        sweep_clearance: [m] the hand's brackets and links are checked against the
            object from this opening beyond its width (where the pipeline's approach ends,
            its ``width_clearance``) down to the width, as the linkage sweeps inwards.
    """

    num_samples: int = field(default=250, metadata=bounds(1, 100_000))
    num_orientations: int = field(default=8, metadata=bounds(1, 64))
    num_closing: int = field(default=3, metadata=bounds(1, 16))
    num_depths: int = field(default=7, metadata=bounds(1, 64))
    depth_step: float = field(default=0.01, metadata=bounds(1e-4, 0.1))
    shallow_depth: float = field(default=0.003, metadata=bounds(0.0, 0.1))
    friction: float = field(default=0.5, metadata=bounds(0.01, 5.0))
    clearance: float = field(default=0.01, metadata=bounds(0.0, 0.1))
    collision_margin: float = field(default=0.002, metadata=bounds(0.0, 0.02))
    min_points: int = field(default=10, metadata=bounds(1, 10_000))
    contact_tolerance: float = field(default=0.003, metadata=bounds(1e-4, 0.05))
    antipodal_share: float = field(default=0.5, metadata=bounds(0.0, 1.0))
    voxel_size: float = field(default=0.005, metadata=bounds(5e-4, 0.05))
    frame_radius: float = field(default=0.012, metadata=bounds(1e-3, 0.2))
    num_perturbations: int = field(default=32, metadata=bounds(1, 1024))
    perturb_rotation: float = field(default=0.08, metadata=bounds(0.0, 0.5))
    perturb_translation: float = field(default=0.004, metadata=bounds(0.0, 0.05))
    perturb_friction: float = field(default=0.3, metadata=bounds(0.0, 0.99))
    num_selected: int = field(default=200, metadata=bounds(1, 100_000))
    nms_translation: float = field(default=0.01, metadata=bounds(0.0, 1.0))
    nms_rotation: float = field(default=0.35, metadata=bounds(0.0, math.pi))
    min_object_width: float = field(default=0.0084, metadata=bounds(0.0, 0.1))
    rest_grasps: int = field(default=40, metadata=bounds(0, 100_000))
    rest_min_prob: float = field(default=0.02, metadata=bounds(0.0, 1.0))
    rest_seeds: int = field(default=48, metadata=bounds(0, 10_000))
    rest_closing: int = field(default=6, metadata=bounds(1, 64))
    table_clearance: float = field(default=0.004, metadata=bounds(0.0, 0.1))
    rest_max_approach_z: float = field(default=0.25, metadata=bounds(-1.0, 1.0))
    sweep_clearance: float = field(default=0.02, metadata=bounds(0.0, 0.2))

    @property
    def cone_cos(self) -> float:
        """cos of the friction cone half-angle ``atan(friction)``."""
        return 1.0 / math.sqrt(1.0 + self.friction**2)
