"""The robot's pose in the camera frame, ``T_camera_base``, from the AprilTags it carries.

``default``: all corners of all visible tags of the layout form one rigid bundle of 4k
points, solved at once by PnP (IPPE for a coplanar bundle, both of its solutions tried, else
SQPnP) and refined by Levenberg-Marquardt on the reprojection error; with depth, the tag
interiors add a metric term (the corners lifted onto each tag's fitted depth plane), solved
jointly with the reprojection error. Works with 1, 2 or 3 tags.

``thesis``: the thesis' recipe, per tag: 3-D corners from the depth, x and y axes from the
bottom-left -> bottom-right and bottom-right -> upper-right corners, z their cross product, the
tag centre as origin; the surest tag gives the base pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from mobigrasp.config import bounds, choices
from mobigrasp.errors import LocalizationError
from mobigrasp.geometry import RigidTransform, orthonormalize, quaternion_from_matrix
from mobigrasp.localization.layout import TagDetection, TagLayout
from mobigrasp.perception.intrinsics import CameraIntrinsics

__all__ = ["LocalizationConfig", "RobotPose", "estimate_base_pose"]


@dataclass(frozen=True)
class LocalizationConfig:
    """``method``: ``default`` (one bundle PnP) or ``thesis``; ``use_depth``: add the tag
    interiors' depth (default method; off by default: on rendered ZED2-like frames the corners
    alone are more accurate, see bench/localization.py, while depth rescues a wrong tag size);
    ``depth_sigma`` [m] / ``pixel_sigma`` [px] weigh the two residuals; ``max_reprojection_px``:
    refuse a solution whose RMS reprojection error is larger."""

    method: Literal["default", "thesis"] = field(
        default="default", metadata=choices("default", "thesis")
    )
    use_depth: bool = False
    depth_sigma: float = field(default=0.005, metadata=bounds(1e-5, 1.0))
    pixel_sigma: float = field(default=0.5, metadata=bounds(1e-3, 100.0))
    max_reprojection_px: float = field(default=8.0, metadata=bounds(0.0, 1000.0))


@dataclass(frozen=True)
class RobotPose:
    """``T_camera_base`` with the tags used, RMS reprojection error [px] and the method."""

    T_camera_base: RigidTransform
    tag_ids: tuple[int, ...]
    reprojection_px: float
    method: str
    used_depth: bool

    def quaternion_wxyz(self) -> NDArray[np.float64]:
        return quaternion_from_matrix(self.T_camera_base.rotation)


def _project(K: NDArray[Any], R: NDArray[Any], t: NDArray[Any], X: NDArray[Any]) -> NDArray[Any]:
    p = X @ R.T + t
    return (p[:, :2] / p[:, 2:3]) * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]


def _tag_plane_corners(
    det: TagDetection, depth: NDArray[np.float32], K: CameraIntrinsics
) -> NDArray[np.float64] | None:
    """(4, 3) [m] the corners lifted onto the plane fitted to the tag interior's depth."""
    import cv2

    H, W = depth.shape
    c = det.corners
    inner = c.mean(axis=0) + 0.8 * (c - c.mean(axis=0))  # stay off the tag's edge
    mask = np.zeros((H, W), np.uint8)
    cv2.fillConvexPoly(mask, np.round(inner).astype(np.int32), 1)
    v, u = np.nonzero(mask)
    z = depth[v, u].astype(float)
    ok = np.isfinite(z)
    if ok.sum() < 12:
        return None
    P = K.backproject(u[ok], v[ok], z[ok])
    for _ in range(2):  # plane fit with one round of outlier rejection
        cen = P.mean(axis=0)
        n = np.linalg.svd(P - cen, full_matrices=False)[2][2]
        r = np.abs((P - cen) @ n)
        keep = r <= max(3 * np.median(r), 1e-4)
        P = P[keep]
    rays = K.backproject(c[:, 0], c[:, 1], np.ones(4))
    denom = rays @ n
    if np.any(np.abs(denom) < 1e-6):
        return None
    return rays * ((cen @ n) / denom)[:, None]


def _bundle(dets: Sequence[TagDetection], layout: TagLayout):  # type: ignore[no-untyped-def]
    X = np.concatenate([layout.corners_base(d.tag_id) for d in dets])
    x = np.concatenate([d.corners for d in dets])
    return X, x


def _solve_pnp(X: NDArray[np.float64], x: NDArray[np.float64], K: NDArray[np.float64]):  # type: ignore[no-untyped-def]
    import cv2

    c = X - X.mean(axis=0)
    planar = np.linalg.svd(c, compute_uv=False)[2] < 1e-6 * max(1.0, float(np.abs(c).max()))
    Xc = np.ascontiguousarray(X, dtype=np.float64)
    xc = np.ascontiguousarray(x, dtype=np.float64)
    cands = []
    if planar:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(Xc, xc, K, None, flags=cv2.SOLVEPNP_IPPE)
        cands = list(zip(rvecs, tvecs))[:n]
    if not cands:
        ok, rv, tv = cv2.solvePnP(Xc, xc, K, None, flags=cv2.SOLVEPNP_SQPNP)
        if ok:
            cands = [(rv, tv)]
    best = None
    for rv, tv in cands:
        rv, tv = cv2.solvePnPRefineLM(Xc, xc, K, None, rv.copy(), tv.copy())
        R = cv2.Rodrigues(rv)[0]
        t = tv.reshape(3)
        if np.any((X @ R.T + t)[:, 2] <= 0):
            continue
        err = float(np.sqrt(np.mean(np.sum((_project(K, R, t, X) - x) ** 2, axis=1))))
        if best is None or err < best[2]:
            best = (R, t, err)
    return best


def _refine_depth(R, t, X, x, lifted, K, cfg):  # type: ignore[no-untyped-def]
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    have = np.array([p is not None for p in lifted])
    P3 = np.concatenate([p for p in lifted if p is not None])
    X3 = np.concatenate([X[4 * i : 4 * i + 4] for i in np.flatnonzero(have)])

    def res(v: NDArray[np.float64]) -> NDArray[np.float64]:
        Rv = Rotation.from_rotvec(v[:3]).as_matrix()
        r_px = (_project(K, Rv, v[3:], X) - x).ravel() / cfg.pixel_sigma
        r_3d = ((X3 @ Rv.T + v[3:]) - P3).ravel() / cfg.depth_sigma
        return np.concatenate([r_px, r_3d])

    v0 = np.concatenate([Rotation.from_matrix(R).as_rotvec(), t])
    sol = least_squares(res, v0, method="lm")
    return Rotation.from_rotvec(sol.x[:3]).as_matrix(), sol.x[3:]


def _thesis(
    dets: Sequence[TagDetection],
    layout: TagLayout,
    depth: NDArray[np.float32] | None,
    K: CameraIntrinsics,
) -> tuple[NDArray[np.float64], TagDetection]:
    if depth is None:
        raise LocalizationError("the thesis' tag method needs a depth image")
    for det in sorted(dets, key=lambda d: -d.decision_margin):
        c_tag = layout.corners_tag(det.tag_id)  # which detected corner is which, in our frame
        bl = int(np.argmin(c_tag[:, 0] + c_tag[:, 1]))
        br = int(np.argmin(-c_tag[:, 0] + c_tag[:, 1]))
        ur = int(np.argmax(c_tag[:, 0] + c_tag[:, 1]))
        uv = np.round(det.corners).astype(int)
        H, W = depth.shape
        if np.any((uv < 0) | (uv >= [W, H])):
            continue
        z = np.array(
            [np.nanmedian(depth[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3]) for u, v in uv]
        )
        if not np.all(np.isfinite(z)):
            continue
        P = K.backproject(det.corners[:, 0], det.corners[:, 1], z)
        xa = P[br] - P[bl]
        ya = P[ur] - P[br]
        za = np.cross(xa, ya)
        R = orthonormalize(
            np.stack(
                [xa / np.linalg.norm(xa), ya / np.linalg.norm(ya), za / np.linalg.norm(za)], axis=1
            )
        )
        T_ct = np.eye(4)
        T_ct[:3, :3] = R
        T_ct[:3, 3] = P.mean(axis=0)
        return T_ct @ np.linalg.inv(layout.poses[det.tag_id]), det
    raise LocalizationError("the thesis' tag method found no tag with depth at all four corners")


def estimate_base_pose(
    detections: Sequence[TagDetection],
    layout: TagLayout,
    intrinsics: CameraIntrinsics,
    *,
    depth: NDArray[np.float32] | None = None,
    config: LocalizationConfig | None = None,
    camera_frame: str = "camera",
) -> RobotPose:
    """``T_camera_base`` from the detections of the layout's tags (others are ignored).

    Raises LocalizationError when no tag of the layout is seen or the solution's reprojection
    error exceeds ``max_reprojection_px``.
    """
    cfg = config or LocalizationConfig()
    dets = [d for d in detections if d.tag_id in layout.poses]
    if not dets:
        seen = sorted({d.tag_id for d in detections})
        raise LocalizationError(
            f"no tag of the robot's layout (ids {list(layout.ids)}) is visible"
            + (f"; seen ids {seen}" if seen else "; no tag at all")
            + ": check the camera's view of the robot and the tag family/ids"
        )
    K = intrinsics.K
    X, x = _bundle(dets, layout)
    used_depth = False
    if cfg.method == "thesis":
        T, det = _thesis(dets, layout, depth, intrinsics)
        X, x = _bundle([det], layout)
        R, t = T[:3, :3], T[:3, 3]
        ids: tuple[int, ...] = (det.tag_id,)
        used_depth = True
    else:
        sol = _solve_pnp(X, x, K)
        if sol is None:
            raise LocalizationError(
                f"PnP found no pose in front of the camera for tags {[d.tag_id for d in dets]}"
            )
        R, t, _ = sol
        if cfg.use_depth and depth is not None:
            lifted = [_tag_plane_corners(d, depth, intrinsics) for d in dets]
            if any(p is not None for p in lifted):
                R, t = _refine_depth(R, t, X, x, lifted, K, cfg)
                used_depth = True
        ids = tuple(d.tag_id for d in dets)
    err = float(np.sqrt(np.mean(np.sum((_project(K, R, t, X) - x) ** 2, axis=1))))
    if err > cfg.max_reprojection_px:
        raise LocalizationError(
            f"robot pose from tags {list(ids)} reprojects with {err:.1f} px RMS error (max "
            f"{cfg.max_reprojection_px} px): wrong tag layout, size or intrinsics?"
        )
    T_cb = RigidTransform.from_rt(orthonormalize(R), t, camera_frame, layout.base_frame)
    return RobotPose(T_cb, ids, err, cfg.method, used_depth)
