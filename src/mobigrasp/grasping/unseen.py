"""The volume a camera could not see behind an observed surface, and the hand's clearance of it.

:func:`unseen_volume` extrudes each observed point along its camera ray, away from the camera,
down to the support plane or a bounded depth; :func:`clear_of` checks hands against such
samples: the open hand's fingers and body over the straight approach, and the fingers' sweep
while they close beyond the contacts. Used by :mod:`mobigrasp.grasping.partial`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from mobigrasp.errors import GraspError
from mobigrasp.grasping.grasp_config import GraspConfig
from mobigrasp.grasping.gripper import ParallelJawGripper
from mobigrasp.grasping.hand_boxes import hand_boxes

__all__ = ["clear_of", "support_plane_unit", "unseen_volume"]

FloatArray = NDArray[np.float64]


def support_plane_unit(plane: tuple[ArrayLike, float]) -> tuple[FloatArray, float]:
    """``(normal, offset)`` of ``normal . p + offset = 0`` with a unit normal; GraspError (a
    PartialCloudError from :mod:`~mobigrasp.grasping.partial`) when it is not a plane."""
    try:
        normal, offset = plane
        n = np.asarray(normal, dtype=float).reshape(3)
        d = float(offset)
    except (TypeError, ValueError):
        raise _plane_error(
            f"the support plane must be (normal (3,), offset) with normal . p + offset = 0, "
            f"got {plane!r}"
        ) from None
    length = float(np.linalg.norm(n))
    if not (np.isfinite(length) and np.isfinite(d)) or length < 1e-9:
        raise _plane_error(f"the support plane's normal {n} must be finite and non-zero")
    return n / length, d / length


def _plane_error(message: str) -> GraspError:
    from mobigrasp.grasping.partial import PartialCloudError

    return PartialCloudError(message)


def unseen_volume(
    points: ArrayLike,
    camera_origin: ArrayLike,
    plane: tuple[ArrayLike, float],
    *,
    depth: float = 0.30,
    step: float = 0.004,
) -> FloatArray:
    """(K, 3) [m] samples of the space hidden behind ``points`` (N, 3) [m]: each point is
    extruded along its ray from ``camera_origin``, away from the camera, from ``step`` behind
    it down to the support ``plane`` or ``depth`` [m], whichever is nearer, one sample every
    ``step``; the samples are thinned to one per ``step`` voxel."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    c = np.asarray(camera_origin, dtype=float).reshape(3)
    n, d = support_plane_unit(plane)
    if len(P) == 0 or depth < step:
        return np.zeros((0, 3))
    ray = P - c
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
    down = ray @ n  # < 0: the ray descends towards the plane
    height = P @ n + d
    with np.errstate(divide="ignore"):
        to_plane = np.where(down < -1e-9, height / -np.minimum(down, -1e-9), np.inf)
    length = np.minimum(depth, to_plane)  # (N,)
    t = step * np.arange(1, math.floor(depth / step) + 1)  # (S,)
    keep = t[None, :] <= length[:, None]  # (N, S)
    rows, cols = np.nonzero(keep)
    samples = P[rows] + ray[rows] * t[cols, None]
    if len(samples) == 0:
        return np.zeros((0, 3))
    keys = np.floor(samples / step).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return samples[np.sort(first)]


def _boxes_hit(
    tree: cKDTree | None,
    points: FloatArray,
    centres: FloatArray,
    rotations: FloatArray,
    halves: FloatArray,
) -> NDArray[np.bool_]:
    """(B,) whether any of ``points`` lies in each of B oriented boxes: centres (B, 3), axes as
    columns (B, 3, 3), half extents (B, 3). One ball query per box, then the exact test on
    every (box, point) pair at once."""
    hit = np.zeros(len(centres), dtype=bool)
    if tree is None or len(centres) == 0:
        return hit
    near = tree.query_ball_point(centres, np.linalg.norm(halves, axis=1), return_sorted=False)
    counts = np.fromiter((len(i) for i in near), dtype=np.int64, count=len(near))
    if counts.sum() == 0:
        return hit
    box = np.repeat(np.arange(len(centres)), counts)
    idx = np.concatenate([np.asarray(i, dtype=np.int64) for i in near if len(i)])
    local = np.einsum("bji,bj->bi", rotations[box], points[idx] - centres[box])
    inside = np.all(np.abs(local) <= halves[box], axis=1)
    hit[np.unique(box[inside])] = True
    return hit


def _in_frames(
    G: FloatArray, c_local: FloatArray, h_local: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Axis-aligned boxes of the grasp frames (centres (N, 3) and half extents (N, 3) in each
    frame ``G`` (N, 4, 4)) as oriented boxes in the cloud's frame."""
    R = G[:, :3, :3]
    return np.einsum("nij,nj->ni", R, c_local) + G[:, :3, 3], R, h_local


def clear_of(
    obstacles: FloatArray,
    poses: FloatArray,
    widths: FloatArray,
    gripper: ParallelJawGripper,
    search: GraspConfig,
    approach_distance: float,
) -> NDArray[np.bool_]:
    """(N,) whether the hands keep clear of ``obstacles`` (K, 3): the open hand's fingers and
    body over the straight approach (from ``approach_distance`` back to the grasp, open to
    ``width + sweep_clearance``), and the fingers' sweep while they close, beyond the contacts
    by more than ``contact_tolerance`` (the fingertips move forward as the RG6 closes)."""
    n = len(poses)
    if n == 0 or len(obstacles) == 0:
        return np.ones(n, dtype=bool)
    tree = cKDTree(obstacles)
    g, m = gripper, search.collision_margin
    w = np.clip(widths, g.min_width, g.max_width)
    w_open = np.clip(w + search.sweep_clearance, g.min_width, g.max_width)
    c, R, h = hand_boxes(g, poses, w_open)  # (N, 7, ...): fingers 0, 1 and body 2
    hit = np.zeros(n, dtype=bool)
    # fingers and body, stretched back along the approach over its length
    back = np.zeros(3)
    back[0] = approach_distance / 2.0
    for k in (0, 1, 2):
        centre = c[:, k] - R[:, k, :, 0] * back[0]
        half = h[:, k] + back + m
        hit |= _boxes_hit(tree, obstacles, centre, R[:, k], half)
    # the fingers' sweep while closing: beyond the contacts, palm to the closed fingertip
    shift = g.tcp_depth(w) - g.tcp_depth(w_open)  # >= 0: the fingertips move forward
    fd_open = g.finger_depth(w_open)
    x_lo, x_hi = -fd_open, g.pad_length / 2.0 + shift
    y_lo = w / 2.0 + search.contact_tolerance
    y_hi = w_open / 2.0 + g.finger_thickness
    for side in (1.0, -1.0):
        c_loc = np.stack([(x_lo + x_hi) / 2.0, side * (y_lo + y_hi) / 2.0, np.zeros(n)], axis=1)
        h_loc = np.stack(
            [(x_hi - x_lo) / 2.0, (y_hi - y_lo) / 2.0, np.full(n, g.finger_height / 2.0)], axis=1
        )
        cc, RR, hh = _in_frames(poses, c_loc, np.maximum(h_loc, 0.0))
        hit |= _boxes_hit(tree, obstacles, cc, RR, hh)
    return ~hit
