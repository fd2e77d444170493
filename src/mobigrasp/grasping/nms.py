"""Grasp pose distances and greedy non-maximum suppression in pose space.

A parallel-jaw grasp turned 180 deg about its approach axis (closing and hand axis negated) is
the same grasp: the rotation distance is the smaller of the two angles.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.errors import GraspError

__all__ = ["grasp_distances", "non_maximum_suppression"]


def grasp_distances(
    pose: ArrayLike, poses: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Translation [m] and rotation [rad] distances from one grasp to N grasps.

    Args:
        pose: (4, 4) ``T_frame_grasp``.
        poses: (N, 4, 4) ``T_frame_grasp``, same frame.

    Returns:
        (N,) centre distances and (N,) rotation angles in [0, pi], the 180 deg flip about the
        approach axis taken into account.
    """
    T = np.asarray(pose, dtype=float)
    Ts = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    dt = np.linalg.norm(Ts[:, :3, 3] - T[:3, 3], axis=1)
    cols = np.einsum("ik,nik->nk", T[:3, :3], Ts[:, :3, :3])  # column-wise dots (N, 3)
    trace = np.maximum(cols.sum(axis=1), cols[:, 0] - cols[:, 1] - cols[:, 2])
    dr = np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))
    return dt, dr


def non_maximum_suppression(
    poses: ArrayLike,
    scores: ArrayLike,
    *,
    translation: float,
    rotation: float,
    max_keep: int | None = None,
) -> NDArray[np.int64]:
    """Greedy NMS: best score first; drop every grasp within ``translation`` AND ``rotation``.

    Ties in ``scores`` keep the input order. No two kept grasps are within both thresholds.

    Args:
        poses: (N, 4, 4) grasp poses, one frame.
        scores: (N,) higher is better.
        translation: [m] centre distance threshold.
        rotation: [rad] rotation distance threshold.
        max_keep: stop after this many (all when None).

    Returns:
        (K,) indices into ``poses``, best first.
    """
    Ts = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    s = np.asarray(scores, dtype=float).reshape(-1)
    if len(s) != len(Ts):
        raise GraspError(f"NMS got {len(Ts)} poses and {len(s)} scores")
    order = np.argsort(-s, kind="stable")
    remaining = Ts[order]
    alive = np.ones(len(order), dtype=bool)
    keep: list[int] = []
    limit = len(order) if max_keep is None else max_keep
    i = 0
    while len(keep) < limit:
        nxt = np.flatnonzero(alive[i:])
        if len(nxt) == 0:
            break
        i += int(nxt[0])
        keep.append(int(order[i]))
        alive[i] = False
        rest = np.flatnonzero(alive[i + 1 :]) + i + 1
        if len(rest):
            dt, dr = grasp_distances(remaining[i], remaining[rest])
            alive[rest[(dt < translation) & (dr < rotation)]] = False
        i += 1
    return np.asarray(keep, dtype=np.int64)
