"""True-stereo depth: a right camera ``baseline`` metres along the left one's x, and depth
from OpenCV's semi-global block matching (StereoSGBM) on the rectified pair.

The simulated pair is rectified by construction (same intrinsics, parallel optical axes), so
``z = f b / d`` for a disparity ``d`` [px]. Textureless surfaces and occlusions give no match
(NaN), as with a real stereo camera.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mobigrasp.config import bounds
from mobigrasp.sim.camera import CameraIntrinsics

__all__ = ["StereoConfig", "stereo_depth"]


@dataclass(frozen=True)
class StereoConfig:
    """StereoSGBM settings.

    Attributes:
        block_size: matching block side [px] (odd).
        max_disparities: at most this many disparity levels (rounded up to 16); the range
            is ``f b / min_depth`` otherwise.
        uniqueness: SGBM's uniqueness ratio [%].
        speckle_window: speckle filter window [px] (0 disables it).
    """

    block_size: int = field(default=5, metadata=bounds(3, 21))
    max_disparities: int = field(default=256, metadata=bounds(16, 1024))
    uniqueness: int = field(default=10, metadata=bounds(0, 100))
    speckle_window: int = field(default=100, metadata=bounds(0, 1000))


def stereo_depth(
    left_rgb: NDArray[np.uint8],
    right_rgb: NDArray[np.uint8],
    intrinsics: CameraIntrinsics,
    baseline: float,
    *,
    min_depth: float = 0.3,
    max_depth: float = 20.0,
    config: StereoConfig | None = None,
) -> NDArray[np.float32]:
    """Depth (H, W) float32 [m] in the left camera, NaN where matching failed or out of range.

    Args:
        left_rgb, right_rgb: (H, W, 3) uint8 rectified images.
        intrinsics: the (shared) intrinsics. baseline: [m], right camera at +x of the left.
    """
    import cv2

    cfg = config or StereoConfig()
    fb = intrinsics.fx * baseline
    n = int(np.ceil(min(fb / min_depth, cfg.max_disparities) / 16.0) * 16)
    bs = cfg.block_size | 1
    sgbm = cv2.StereoSGBM_create(  # type: ignore[attr-defined]
        minDisparity=0,
        numDisparities=n,
        blockSize=bs,
        P1=8 * bs * bs,
        P2=32 * bs * bs,
        uniquenessRatio=cfg.uniqueness,
        speckleWindowSize=cfg.speckle_window,
        speckleRange=2,
        disp12MaxDiff=1,
        mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    )
    gl = cv2.cvtColor(left_rgb, cv2.COLOR_RGB2GRAY)
    gr = cv2.cvtColor(right_rgb, cv2.COLOR_RGB2GRAY)
    disp = sgbm.compute(gl, gr).astype(np.float32) / 16.0
    with np.errstate(divide="ignore"):
        z = np.where(disp > 0, fb / disp, np.nan).astype(np.float32)
    z[(z < min_depth) | (z > max_depth)] = np.nan
    return z
