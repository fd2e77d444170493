"""Object clouds: mask -> points, outlier removal, voxel downsampling (all vectorised)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds
from mobigrasp.errors import PerceptionError
from mobigrasp.perception.frame import RGBDFrame

__all__ = [
    "CloudFilterConfig",
    "object_cloud",
    "radius_filter",
    "statistical_outlier_filter",
    "voxel_downsample",
]


@dataclass(frozen=True)
class CloudFilterConfig:
    """Outlier removal for object clouds.

    ``nb_neighbors`` / ``std_ratio``: statistical filter (drop points whose mean distance to
    their neighbours exceeds the mean by ``std_ratio`` standard deviations). ``radius`` /
    ``min_neighbors``: radius filter (0 turns it off). ``max_points``: random subsample above.
    """

    nb_neighbors: int = field(default=8, metadata=bounds(1, 1000))
    std_ratio: float = field(default=2.0, metadata=bounds(0.0, 100.0))
    radius: float = field(default=0.0, metadata=bounds(0.0, 1.0))
    min_neighbors: int = field(default=4, metadata=bounds(1, 1000))
    max_points: int = field(default=2500, metadata=bounds(10, 10**7))
    min_points: int = field(default=30, metadata=bounds(3, 10**6))
    seed: int = 0


def _check_points(points: ArrayLike) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise PerceptionError(f"points must have shape (N, 3), got {p.shape}")
    return p[np.all(np.isfinite(p), axis=1)]


def statistical_outlier_filter(
    points: ArrayLike, nb_neighbors: int = 16, std_ratio: float = 2.0
) -> NDArray[np.bool_]:
    """(N,) bool inlier mask of points (N, 3) [m] by the statistical criterion: a point whose
    mean distance to its ``nb_neighbors`` nearest neighbours exceeds the mean of those means by
    ``std_ratio`` standard deviations is an outlier (Open3D's ``remove_statistical_outlier``)."""
    import open3d as o3d

    p = np.asarray(points, dtype=np.float64)
    if len(p) <= nb_neighbors:
        return np.ones(len(p), bool)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
    _, keep = cloud.remove_statistical_outlier(nb_neighbors, std_ratio)
    out = np.zeros(len(p), bool)
    out[np.asarray(keep, dtype=np.int64)] = True
    return out


def radius_filter(points: ArrayLike, radius: float, min_neighbors: int) -> NDArray[np.bool_]:
    """(N,) bool mask of points with at least ``min_neighbors`` others within ``radius`` [m]."""
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=np.float64)
    if len(p) == 0:
        return np.zeros(0, bool)
    counts = cKDTree(p).query_ball_point(p, r=radius, return_length=True)
    return np.asarray(counts) - 1 >= min_neighbors


def voxel_downsample(points: ArrayLike, voxel: float) -> NDArray[np.float64]:
    """Centroids (M, 3) [m] of the points (N, 3) in each occupied voxel of side ``voxel``."""
    p = np.asarray(points, dtype=np.float64)
    if voxel <= 0 or len(p) == 0:
        return p.copy()
    keys = np.floor(p / voxel).astype(np.int64)
    _, inv, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    out = np.zeros((len(counts), 3))
    np.add.at(out, inv, p)
    return out / counts[:, None]


def object_cloud(
    frame: RGBDFrame, mask: ArrayLike, config: CloudFilterConfig | None = None
) -> NDArray[np.float64]:
    """Camera-frame points (N, 3) float64 [m] of ``mask`` (H, W) bool with outliers removed.

    Raises PerceptionError when fewer than ``min_points`` survive.
    """
    cfg = config or CloudFilterConfig()
    m = np.asarray(mask, dtype=bool)
    if m.shape != frame.shape:
        raise PerceptionError(f"mask is {m.shape} but the frame is {frame.shape}")
    p = frame.points(m)
    if len(p) > cfg.max_points:
        rng = np.random.default_rng(cfg.seed)
        p = p[np.sort(rng.choice(len(p), cfg.max_points, replace=False))]
    if cfg.std_ratio > 0 and len(p) > cfg.nb_neighbors:
        p = p[statistical_outlier_filter(p, cfg.nb_neighbors, cfg.std_ratio)]
    if cfg.radius > 0:
        p = p[radius_filter(p, cfg.radius, cfg.min_neighbors)]
    if len(p) < cfg.min_points:
        raise PerceptionError(
            f"the object cloud has {len(p)} points after filtering (need {cfg.min_points}); the "
            "mask has too little valid depth"
        )
    return p
