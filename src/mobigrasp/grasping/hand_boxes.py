"""The parallel-jaw hand as oriented boxes: fingers, body, and the RG6's brackets and links.

One home for the hand's volume, used by grasp generation (a grasp on an object resting on a
table must keep every box above it) and by the planner's collision checks
(:mod:`mobigrasp.planning.collision`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.grasping.gripper import ParallelJawGripper

__all__ = ["HAND_PARTS", "box_corners", "hand_boxes", "hand_lowest"]

FloatArray = NDArray[np.float64]

# The RG6's linkage as built in the simulation (sim/rg6.py, after the RG6's drawings): the
# driver link pivots in the palm plane, ``_RG6_INSET`` outside the pad's inner face, and ends at
# the fingertip bracket; the follower link runs parallel, offset by ``_RG6_FOLLOWER_OFFSET`` at
# ``_RG6_FOLLOWER_DIRECTION`` from the approach axis; both are rods of ``_RG6_LINK_RADIUS``.
_RG6_INSET = 0.030  # [m]
_RG6_FOLLOWER_OFFSET = 0.012  # [m]
_RG6_FOLLOWER_DIRECTION = np.deg2rad(124.0)
_RG6_LINK_RADIUS = 0.004  # [m]
_RG6_BRACKET_HALF = 0.004  # [m] half thickness of the bracket along the approach
#: box index -> part: fingers (pad to palm), palm/body, brackets, linkages (each +y, -y)
HAND_PARTS = ("finger", "finger", "body", "bracket", "bracket", "linkage", "linkage")


def hand_boxes(
    gripper: ParallelJawGripper, T_frame_grasp: ArrayLike, width: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The hand as seven oriented boxes per grasp (parts in :data:`HAND_PARTS`).

    0, 1: the fingers (+y, -y): pad thickness, from the palm plane to ``pad_length / 2``
    beyond the grasp centre (the fingertips); 2: the palm/body from the flange to the palm plane;
    3, 4: the brackets joining each pad's back to the links; 5, 6: each finger's two parallel
    links (the parallelogram at the finger angle of ``width``). For a rigid hand
    (``link_length == 0``) boxes 3 to 6 repeat the fingers. Together they cover every colliding
    geom of the simulated RG6 (tests/planning/test_sim_geometry.py).


    Args:
        T_frame_grasp: (N, 4, 4) [m] grasp frames, any one frame.
        width: (N,) or scalar commanded opening [m].

    Returns:
        centres (N, 7, 3) [m] in the grasps' frame, rotations (N, 7, 3, 3) (box axes as
        columns), half extents (N, 7, 3) [m].
    """
    g = gripper
    G = np.asarray(T_frame_grasp, dtype=float).reshape(-1, 4, 4)
    n = len(G)
    w = np.broadcast_to(np.asarray(width, dtype=float).reshape(-1), (n,))
    fd = g.finger_depth(w)
    x_tip = g.pad_length / 2.0
    local_c = np.zeros((n, 7, 3))
    local_R = np.broadcast_to(np.eye(3), (n, 7, 3, 3)).copy()
    half = np.zeros((n, 7, 3))
    zeros = np.zeros(n)
    for k, side in enumerate((1.0, -1.0)):
        local_c[:, k] = np.stack(
            [(x_tip - fd) / 2.0, side * (w / 2.0 + g.finger_thickness / 2.0), zeros], axis=1
        )
        half[:, k] = np.stack(
            [
                (x_tip + fd) / 2.0,
                np.full(n, g.finger_thickness / 2.0),
                np.full(n, g.finger_height / 2.0),
            ],
            axis=1,
        )
    px, py, pz = g.palm_size
    local_c[:, 2] = np.stack([-fd - px / 2.0, zeros, zeros], axis=1)
    half[:, 2] = np.array([px / 2.0, py / 2.0, pz / 2.0])
    if g.link_length > 0.0:
        t, r, L = g.finger_thickness, _RG6_LINK_RADIUS, g.link_length
        theta = np.asarray(g.finger_angle(w), dtype=float)
        fa = _RG6_FOLLOWER_OFFSET * np.cos(_RG6_FOLLOWER_DIRECTION)  # along the approach
        fc = _RG6_FOLLOWER_OFFSET * np.sin(_RG6_FOLLOWER_DIRECTION)  # outwards
        for k, side in enumerate((1.0, -1.0)):
            local_c[:, 3 + k] = np.stack(
                [zeros, side * (w / 2.0 + (t + _RG6_INSET) / 2.0), zeros], axis=1
            )
            half[:, 3 + k] = [_RG6_BRACKET_HALF, (_RG6_INSET - t) / 2.0, g.finger_height / 2.0]
            # links from the pivot (palm plane) along u; the follower offset o from the driver
            u = np.stack([np.cos(theta), side * np.sin(theta), zeros], axis=1)
            v = np.stack([-side * np.sin(theta), np.cos(theta), zeros], axis=1)
            a = fa * u[:, 0] + side * fc * u[:, 1]
            b = fa * v[:, 0] + side * fc * v[:, 1]
            lo_u, hi_u = np.minimum(a, 0.0) - r, L + np.maximum(a, 0.0) + r
            lo_v, hi_v = np.minimum(b, 0.0) - r, np.maximum(b, 0.0) + r
            pivot = np.stack(
                [-fd, np.full(n, side * (g.width_offset / 2.0 + _RG6_INSET)), zeros], 1
            )
            local_c[:, 5 + k] = (
                pivot + u * ((lo_u + hi_u) / 2.0)[:, None] + v * ((lo_v + hi_v) / 2.0)[:, None]
            )
            local_R[:, 5 + k] = np.stack([u, v, np.broadcast_to([0.0, 0.0, 1.0], (n, 3))], axis=2)
            half[:, 5 + k] = np.stack([(hi_u - lo_u) / 2.0, (hi_v - lo_v) / 2.0, np.full(n, r)], 1)
    else:
        local_c[:, 3:5] = local_c[:, 5:7] = local_c[:, 0:2]
        half[:, 3:5] = half[:, 5:7] = half[:, 0:2]
    R = G[:, :3, :3]
    centres = np.einsum("nij,nkj->nki", R, local_c) + G[:, None, :3, 3]
    rots = np.einsum("nij,nkjl->nkil", R, local_R)
    return centres, rots, half


def box_corners(c: FloatArray, R: FloatArray, h: FloatArray) -> FloatArray:
    """The 8 corners (B, 8, 3) of B boxes: centres (B, 3), axes as columns (B, 3, 3), half
    extents (B, 3)."""
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
    local = signs[None] * h[:, None, :]  # (B, 8, 3)
    return np.einsum("bij,bkj->bki", R, local) + c[:, None, :]


def hand_lowest(
    gripper: ParallelJawGripper, T_frame_grasp: ArrayLike, width: ArrayLike
) -> FloatArray:
    """(N,) [m] the lowest z, in the grasps' frame, of any of the hand's boxes at ``width``."""
    c, R, h = hand_boxes(gripper, T_frame_grasp, width)
    n = len(c)
    return (
        box_corners(c.reshape(-1, 3), R.reshape(-1, 3, 3), h.reshape(-1, 3))
        .reshape(n, -1, 3)[..., 2]
        .min(axis=1)
    )
