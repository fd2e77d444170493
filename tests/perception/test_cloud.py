"""Object-cloud filters."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.errors import PerceptionError
from mobigrasp.perception import (
    CameraIntrinsics,
    CloudFilterConfig,
    RGBDFrame,
    object_cloud,
    radius_filter,
    statistical_outlier_filter,
    voxel_downsample,
)


def _blob_with_outliers(seed: int = 0):
    rng = np.random.default_rng(seed)
    inl = rng.normal(0, 0.01, (2000, 3)) + np.array([0.0, 0.0, 1.0])
    out = rng.uniform(-0.5, 0.5, (40, 3)) + np.array([0.0, 0.0, 1.0])
    return np.vstack([inl, out]), np.r_[np.ones(2000, bool), np.zeros(40, bool)]


def test_statistical_filter_drops_outliers() -> None:
    p, truth = _blob_with_outliers()
    keep = statistical_outlier_filter(p, 16, 2.0)
    assert not keep[~truth].any() and keep[truth].mean() > 0.95


def test_radius_filter_drops_isolated_points() -> None:
    p, truth = _blob_with_outliers(1)
    keep = radius_filter(p, 0.01, 4)
    assert keep[~truth].mean() < 0.05 and keep[truth].mean() > 0.8


def test_voxel_downsample_keeps_one_point_per_voxel() -> None:
    rng = np.random.default_rng(2)
    p = rng.uniform(0, 0.1, (5000, 3))
    d = voxel_downsample(p, 0.02)
    assert len(d) == 125 and np.all((d >= 0) & (d <= 0.1))


def test_object_cloud_from_mask_and_errors() -> None:
    intr = CameraIntrinsics(100.0, 100.0, 31.5, 23.5, 64, 48)
    depth = np.full((48, 64), 1.0, np.float32)
    depth[::2] = np.nan
    frame = RGBDFrame(np.zeros((48, 64, 3), np.uint8), depth, intr)
    mask = np.zeros((48, 64), bool)
    mask[10:30, 10:30] = True
    pts = object_cloud(frame, mask, CloudFilterConfig(std_ratio=0.0))
    assert pts.shape == (200, 3) and np.allclose(pts[:, 2], 1.0)
    with pytest.raises(PerceptionError, match="after filtering"):
        object_cloud(frame, np.zeros((48, 64), bool))
    with pytest.raises(PerceptionError, match="mask is"):
        object_cloud(frame, np.zeros((10, 10), bool))
