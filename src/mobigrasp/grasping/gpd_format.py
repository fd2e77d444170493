"""Conversions between :class:`GraspSet` and GPD's hand description and the thesis' rows.

GPD describes a hand by its orientation columns (approach, binormal, axis) and the position of
the hand bottom (the palm plane, where the fingers start). In mobigrasp's grasp frame those
columns are exactly x, y, z, and the grasp centre lies ``gripper.finger_depth(width)`` ahead of
the bottom along the approach::

    bottom = centre - approach * finger_depth(width)

(constant for a GPD hand; shorter at wide openings for the RG6). ``width`` is the object width
between the pads, as GPD's grasp width.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.errors import GraspError
from mobigrasp.geometry.rows import grasps_from_rows14, rows14_from_grasps
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.grasping.gripper import ParallelJawGripper

__all__ = [
    "GpdHands",
    "gpd_rows_from_grasps",
    "grasp_set_from_rows14",
    "grasps_from_gpd",
    "grasps_from_gpd_rows",
    "rows14_from_grasp_set",
    "to_gpd",
]


@dataclass(frozen=True)
class GpdHands:
    """N hands as GPD writes them, in one frame.

    Attributes:
        bottoms: (N, 3) [m] hand bottom (palm plane centre) positions.
        approach, binormal, axis: (N, 3) unit columns of GPD's hand orientation.
        widths: (N,) [m] object width between the fingers.
        scores: (N,) grasp scores.
    """

    bottoms: NDArray[np.float64]
    approach: NDArray[np.float64]
    binormal: NDArray[np.float64]
    axis: NDArray[np.float64]
    widths: NDArray[np.float64]
    scores: NDArray[np.float64]

    @property
    def rotations(self) -> NDArray[np.float64]:
        """(N, 3, 3) with columns (approach, binormal, axis)."""
        return np.stack([self.approach, self.binormal, self.axis], axis=-1)


def to_gpd(grasps: GraspSet, gripper: ParallelJawGripper) -> GpdHands:
    """GPD's description of ``grasps`` (same frame); ``gripper`` gives the finger depth."""
    _check_gripper(grasps, gripper)
    R = grasps.poses[:, :3, :3]
    depth = gripper.finger_depth(grasps.widths).reshape(-1, 1)
    bottoms = grasps.centers - R[:, :, 0] * depth
    return GpdHands(
        bottoms,
        R[:, :, 0].copy(),
        R[:, :, 1].copy(),
        R[:, :, 2].copy(),
        np.array(grasps.widths),
        np.array(grasps.quality),
    )


def grasps_from_gpd(
    hands: GpdHands, gripper: ParallelJawGripper, *, frame: str = "object"
) -> GraspSet:
    """GraspSet of GPD hands; the columns are re-orthonormalised (GPD writes floats)."""
    U, _, Vt = np.linalg.svd(hands.rotations)
    R = U @ Vt
    if np.any(np.linalg.det(R) < 0):
        raise GraspError(
            "a GPD hand's (approach, binormal, axis) columns are left-handed; GPD's axis must be "
            "approach x binormal"
        )
    widths = np.asarray(hands.widths, dtype=float)
    poses = np.zeros((len(R), 4, 4))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = hands.bottoms + R[:, :, 0] * gripper.finger_depth(widths).reshape(-1, 1)
    poses[:, 3, 3] = 1.0
    return GraspSet(
        poses, widths, np.clip(hands.scores, 0.0, 1.0), _no_sim(len(R)), gripper.name, frame
    )


def gpd_rows_from_grasps(grasps: GraspSet, gripper: ParallelJawGripper) -> NDArray[np.float64]:
    """GPD grasp-file rows (N, 14): ``[x y z r11 r12 ... r33 width score]``, bottom position,
    rotation row-major with columns (approach, binormal, axis)."""
    h = to_gpd(grasps, gripper)
    return np.hstack([h.bottoms, h.rotations.reshape(-1, 9), h.widths[:, None], h.scores[:, None]])


def grasps_from_gpd_rows(
    rows: ArrayLike, gripper: ParallelJawGripper, *, frame: str = "object"
) -> GraspSet:
    """Inverse of :func:`gpd_rows_from_grasps`."""
    r = np.asarray(rows, dtype=float)
    if r.ndim != 2 or r.shape[1] != 14:
        raise GraspError(f"GPD rows must have shape (N, 14), got {r.shape}")
    R = r[:, 3:12].reshape(-1, 3, 3)
    hands = GpdHands(r[:, :3], R[:, :, 0], R[:, :, 1], R[:, :, 2], r[:, 12], r[:, 13])
    return grasps_from_gpd(hands, gripper, frame=frame)


def rows14_from_grasp_set(grasps: GraspSet) -> NDArray[np.float64]:
    """The thesis' (N, 14) grasp matrix ``[r11 r12 r13 x ... r33 z width score]``."""
    return rows14_from_grasps(grasps.poses, grasps.widths, grasps.quality)


def grasp_set_from_rows14(
    rows: ArrayLike, gripper: str = "rg6", *, frame: str = "object"
) -> GraspSet:
    """A GraspSet from the thesis' (N, 14) grasp matrix (score clipped to [0, 1])."""
    try:
        poses, widths, scores = grasps_from_rows14(rows)
    except ValueError as e:
        raise GraspError(str(e)) from e
    return GraspSet(poses, widths, np.clip(scores, 0.0, 1.0), _no_sim(len(widths)), gripper, frame)


def _check_gripper(grasps: GraspSet, gripper: ParallelJawGripper) -> None:
    if grasps.gripper != gripper.name:
        raise GraspError(
            f"grasps were made for the {grasps.gripper!r} gripper, not {gripper.name!r}; "
            "convert them with the gripper they belong to"
        )


def _no_sim(n: int) -> NDArray[np.float64]:
    return np.full(n, np.nan)  # not validated in physics
