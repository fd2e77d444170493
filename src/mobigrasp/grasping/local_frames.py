"""The working cloud of the hand search and GPD-style local reference frames on it.

The model's surface cloud is averaged on a voxel grid (points and normals), so the cost of the
search does not depend on how densely the objects package sampled the surface. Each seed gets a
local frame from the covariance of the normals around it (GPD's "local reference frame"): the
dominant eigenvector is the smoothed surface normal, the weakest one the direction along which
the normals do not turn (the axis of a cylinder, the edge of a box), the hand axis of the first
closing plane.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from mobigrasp.errors import GraspError

__all__ = ["hand_rotations", "local_frames", "voxel_cloud"]


def voxel_cloud(
    points: NDArray[np.float64], normals: NDArray[np.float64], voxel: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean point and mean (renormalised) normal per occupied voxel.

    Args:
        points: (N, 3) [m] surface points, object frame.
        normals: (N, 3) outward normals of ``points``.
        voxel: [m] voxel edge.

    Returns:
        (M, 3) points and (M, 3) unit normals, M <= N, in a deterministic order.
    """
    P = np.asarray(points, dtype=float)
    Nn = np.asarray(normals, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0 or Nn.shape != P.shape:
        raise GraspError(
            f"the surface cloud must be (N, 3) points with (N, 3) normals, N > 0; got points "
            f"{P.shape} and normals {Nn.shape}"
        )
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Nn))):
        raise GraspError("the surface cloud has non-finite points or normals; rebuild the model")
    lengths = np.linalg.norm(Nn, axis=1)
    if np.any(lengths < 1e-9):
        raise GraspError(
            f"{int(np.sum(lengths < 1e-9))} surface normals are zero; rebuild the surface cloud"
        )
    Nn = Nn / lengths[:, None]
    keys = np.floor((P - P.min(axis=0)) / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    m = len(counts)
    P_out = np.stack([np.bincount(inverse, P[:, k], m) for k in range(3)], axis=1) / counts[:, None]
    N_sum = np.stack([np.bincount(inverse, Nn[:, k], m) for k in range(3)], axis=1)
    n_len = np.linalg.norm(N_sum, axis=1)
    keep = n_len > 1e-6 * counts  # voxels on a sheet seen from both sides cancel out: drop them
    return P_out[keep], N_sum[keep] / n_len[keep, None]


def local_frames(
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    seeds: NDArray[np.int64],
    radius: float,
    *,
    tree: cKDTree | None = None,
    max_neighbours: int = 48,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Smoothed normal and curvature axis at each seed from the normals within ``radius``.

    Args:
        points, normals: (M, 3) working cloud [m] and its unit outward normals.
        seeds: (S,) indices into ``points``.
        radius: [m] neighbourhood radius.

    Returns:
        normal (S, 3): unit, outward (sign of the seed's own normal);
        axis (S, 3): unit, orthogonal to ``normal``; the minor principal direction of the
        normal covariance (the direction of least normal change).
    """
    tree = tree if tree is not None else cKDTree(points)
    k = min(max_neighbours, len(points))
    dist, idx = tree.query(points[seeds], k=k, distance_upper_bound=radius)
    dist = dist.reshape(len(seeds), k)
    idx = idx.reshape(len(seeds), k)
    valid = np.isfinite(dist)
    nb = normals[np.where(valid, idx, 0)] * valid[..., None]  # (S, k, 3), zero where missing
    cov = np.einsum("ski,skj->sij", nb, nb)
    _, vecs = np.linalg.eigh(cov)  # ascending eigenvalues
    normal = vecs[:, :, 2]
    normal *= np.where(np.sum(normal * normals[seeds], axis=1) < 0, -1.0, 1.0)[:, None]
    axis = vecs[:, :, 0]
    axis -= normal * np.sum(axis * normal, axis=1, keepdims=True)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return normal, axis


def hand_rotations(
    normal: NDArray[np.float64],
    axis: NDArray[np.float64],
    num_closing: int,
    num_orientations: int,
) -> NDArray[np.float64]:
    """Hand orientations at each seed, GPD-style.

    For closing plane j the hand axis is the curvature axis turned about the normal by
    ``j * 180 / num_closing`` deg; the approach is the inward normal turned about that hand axis
    by ``-90 + k * 180 / num_orientations`` deg. Columns are the grasp frame's (approach x,
    closing y, hand axis z), ``y = z x x``.

    Args:
        normal, axis: (S, 3) from :func:`local_frames`.

    Returns:
        (S, num_closing * num_orientations, 3, 3) rotation matrices ``R_object_grasp``.
    """
    binormal = np.cross(normal, axis)
    psi = np.arange(num_closing) * np.pi / num_closing
    phi = -np.pi / 2 + np.arange(num_orientations) * np.pi / num_orientations
    # hand axes (S, J, 3), all orthogonal to the normal
    z = np.cos(psi)[None, :, None] * axis[:, None] + np.sin(psi)[None, :, None] * binormal[:, None]
    v = -normal[:, None, :]  # inward normal, orthogonal to z
    zxv = np.cross(z, v)  # (S, J, 3)
    # approach (S, J, K, 3): Rodrigues for v orthogonal to z
    x = (
        np.cos(phi)[None, None, :, None] * v[:, :, None]
        + np.sin(phi)[None, None, :, None] * zxv[:, :, None]
    )
    zk = np.broadcast_to(z[:, :, None], x.shape)
    y = np.cross(zk, x)
    R = np.stack([x, y, zk], axis=-1)  # columns x, y, z
    return R.reshape(len(normal), num_closing * num_orientations, 3, 3)
