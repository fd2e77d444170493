"""Synthetic camera images of tag36h11 tags at known poses (for the localisation tests)."""

from __future__ import annotations

import numpy as np

from mobigrasp.localization import TagLayout
from mobigrasp.perception import CameraIntrinsics


def marker(tag_id: int, px: int = 200) -> np.ndarray:
    """(S, S) uint8: the tag with a one-cell white quiet zone; black square = 8/10 of S."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    cells = cv2.aruco.generateImageMarker(d, tag_id, 8, borderBits=1)
    cells = np.pad(cells, 1, constant_values=255)
    return np.kron(cells, np.ones((px // 10, px // 10), np.uint8))


def render_tags(
    intr: CameraIntrinsics,
    layout: TagLayout,
    T_camera_base: np.ndarray,
    ids=None,
    background: int = 90,
) -> tuple[np.ndarray, np.ndarray]:
    """Grey image (H, W) uint8 and depth (H, W) float32 [m] of the layout's tags.

    The marker image is placed so that the detector's tag frame (x towards the image's
    column 0 side... as measured from pupil_apriltags on an upright cv2.aruco image:
    x_det = -columns, y_det = -rows) maps through ``layout.T_tag_detector`` into the tag frame.
    """
    import cv2

    H, W = intr.height, intr.width
    img = np.full((H, W), background, np.uint8)
    depth = np.full((H, W), np.nan, np.float32)
    K = intr.K
    for tag_id in ids if ids is not None else layout.ids:
        m = marker(tag_id)
        S = m.shape[0]
        size = layout.sizes[tag_id]
        scale = size / (0.8 * S)
        # marker pixel (c, r) -> detector tag frame (x, y, 0)
        M = np.array([[-scale, 0, scale * S / 2], [0, -scale, scale * S / 2], [0, 0, 1]])
        T_cd = T_camera_base @ layout.poses[tag_id] @ layout.T_tag_detector
        Hm = K @ np.column_stack([T_cd[:3, 0], T_cd[:3, 1], T_cd[:3, 3]]) @ M
        warped = cv2.warpPerspective(m, Hm, (W, H), flags=cv2.INTER_LINEAR, borderValue=0)
        cover = cv2.warpPerspective(
            np.ones_like(m), Hm, (W, H), flags=cv2.INTER_NEAREST, borderValue=0
        ).astype(bool)
        img[cover] = warped[cover]
        v, u = np.nonzero(cover)
        rays = intr.backproject(u, v, np.ones(len(u)))
        n = T_cd[:3, 2]
        z = (T_cd[:3, 3] @ n) / (rays @ n)
        depth[v, u] = z
    return img, depth
