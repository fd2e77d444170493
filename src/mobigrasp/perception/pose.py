"""6-D pose of a known object from its partial camera-frame cloud, with named presets.

- ``thesis``: the thesis' recipe, kept for comparison: RANSAC on FPFH features (Open3D) at voxel
  sizes 0.1 / 0.05 / 0.025 / 0.01 m with maximum correspondence distances 0.3 / 0.2 / 0.07 /
  0.05 m and 10000 iterations each, the result of lowest inlier RMSE kept, then six
  point-to-point ICP passes with thresholds 0.5 / 2^k m, k = 0..5 (model registered to the view).
- ``default``: the object rests on the support plane. For each stable resting pose of the model
  and a coarse grid of yaw angles, the model's camera-facing surface is centred on the view in
  the plane and the hypothesis is scored by the truncated distance of the view to the model
  (all hypotheses in one vectorised pass); the best few are refined by point-to-plane ICP with
  a Tukey kernel registering the partial view into the model. Symmetric objects skip the
  yaw search about their axis. Without a plane, the hypotheses are the 24 axis permutations
  of the principal axes.

Both presets end with the same check: ``fitness`` (fraction of view points within
``inlier_distance`` of the posed model) and ``rmse`` of those inliers; an estimate outside the
thresholds is returned with ``accepted=False`` and the reason, and must not be used.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds, choices, from_mapping
from mobigrasp.errors import ConfigError
from mobigrasp.geometry import RigidTransform
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.segmentation import Plane

__all__ = [
    "PoseConfig",
    "PoseEstimate",
    "estimate_pose",
    "free_space_violation",
    "noise_sigma",
    "pose_preset",
    "score_pose",
]


@dataclass(frozen=True)
class PoseConfig:
    """Pose-estimation parameters; build the named ones with :func:`pose_preset`."""

    method: Literal["thesis", "default"] = field(
        default="default", metadata=choices("thesis", "default")
    )
    # thesis recipe
    voxel_sizes: tuple[float, ...] = (0.1, 0.05, 0.025, 0.01)
    max_correspondence: tuple[float, ...] = (0.3, 0.2, 0.07, 0.05)
    ransac_iterations: int = field(default=10000, metadata=bounds(1, 10**7))
    icp_thresholds: tuple[float, ...] = tuple(0.5 / 2**k for k in range(6))
    # default recipe
    yaw_steps: int = field(default=24, metadata=bounds(1, 720))
    max_stable_poses: int = field(default=8, metadata=bounds(1, 64))
    min_stable_probability: float = field(default=0.01, metadata=bounds(0.0, 1.0))
    search_points: int = field(default=300, metadata=bounds(10, 100000))
    search_truncation: float = field(default=0.02, metadata=bounds(1e-4, 1.0))
    search_resolution: float = field(default=0.003, metadata=bounds(1e-4, 0.1))
    refine_candidates: int = field(default=3, metadata=bounds(1, 100))
    icp_points: int = field(default=500, metadata=bounds(10, 10**6))
    icp_distance: float = field(default=0.02, metadata=bounds(1e-4, 1.0))
    icp_iterations: int = field(default=20, metadata=bounds(1, 1000))
    tukey_k: float = field(default=0.01, metadata=bounds(1e-5, 1.0))
    # acceptance (both presets)
    inlier_distance: float = field(default=0.01, metadata=bounds(1e-4, 1.0))
    min_fitness: float = field(default=0.8, metadata=bounds(0.0, 1.0))
    max_rmse: float = field(default=0.006, metadata=bounds(0.0, 1.0))
    depth_noise_coeff: float = field(default=0.0037, metadata=bounds(0.0, 1.0))  # ZED2 HD720
    free_space_margin: float = field(default=0.015, metadata=bounds(0.0, 1.0))
    max_free_space_violation: float = field(default=0.1, metadata=bounds(0.0, 1.0))
    min_points: int = field(default=30, metadata=bounds(3, 10**6))
    score_points: int = field(default=3000, metadata=bounds(10, 10**7))
    seed: int = 0

    def __post_init__(self) -> None:
        if len(self.voxel_sizes) != len(self.max_correspondence):
            raise ConfigError(
                "PoseConfig.voxel_sizes and max_correspondence must have equal length"
            )


def pose_preset(name: str, **overrides: Any) -> PoseConfig:
    """The named preset (``thesis`` or ``default``), with optional checked overrides."""
    if name not in ("thesis", "default"):
        raise ConfigError(f"unknown pose preset {name!r}; choose thesis or default")
    return from_mapping(PoseConfig, {"method": name}, **overrides)


@dataclass(frozen=True)
class PoseEstimate:
    """Result of a pose estimate. ``T_camera_object`` is None when nothing was found; when
    ``accepted`` is False it must not be used (``reason`` says why)."""

    T_camera_object: RigidTransform | None
    fitness: float
    rmse: float
    accepted: bool
    reason: str
    method: str = "default"
    seconds: float = 0.0
    object_name: str = ""


# --- model caches ------------------------------------------------------------------------------
class _ModelData:
    def __init__(self, model: ObjectModel) -> None:
        from scipy.spatial import cKDTree

        self.model = model
        self.points = np.array(model.points, dtype=float)
        self.normals = np.array(model.normals, dtype=float)
        self.tree = cKDTree(self.points)
        self.normal_dot = np.einsum("ij,ij->i", self.normals, self.points)  # (N,) n . p
        self._stable: NDArray[np.float64] | None = None
        self._o3d: Any = None
        self._field: Any = None

    def stable_poses(self, cfg: PoseConfig) -> NDArray[np.float64]:
        """(K, 4, 4) T_rest_object: the model resting on z = 0 of a plane frame, z up."""
        if self._stable is None:
            import trimesh

            mesh = self.model.to_trimesh()
            try:
                T, prob = trimesh.poses.compute_stable_poses(mesh)
                order = np.argsort(-np.asarray(prob))
                keep = [i for i in order if prob[i] >= cfg.min_stable_probability]
                T = np.asarray(T)[keep[: cfg.max_stable_poses]]
            except Exception:  # degenerate hull: fall back to the six box faces
                T = np.zeros((0, 4, 4))
            if len(T) == 0:
                from scipy.spatial.transform import Rotation

                R = Rotation.from_rotvec(
                    [
                        [0, 0, 0],
                        [np.pi, 0, 0],
                        [np.pi / 2, 0, 0],
                        [-np.pi / 2, 0, 0],
                        [0, np.pi / 2, 0],
                        [0, -np.pi / 2, 0],
                    ]
                ).as_matrix()
                T = np.tile(np.eye(4), (6, 1, 1))
                T[:, :3, :3] = R
                low = np.einsum("kij,nj->kni", R, self.points)[:, :, 2].min(axis=1)
                T[:, 2, 3] = -low
            self._stable = T
        return self._stable

    def distance(self, p: NDArray[np.float64], trunc: float, res: float) -> NDArray[np.float64]:
        """Distances (...,) [m] of object-frame points (..., 3) to the model surface, truncated
        at ``trunc``, looked up in a cached distance field of voxel ``res``."""
        if self._field is None or self._field[0] != (trunc, res):
            from scipy import ndimage

            lo = self.points.min(axis=0) - trunc - res
            shape = np.ceil((self.points.max(axis=0) + trunc + res - lo) / res).astype(int) + 1
            occ = np.ones(shape, bool)
            idx = np.floor((self.points - lo) / res + 0.5).astype(int)
            occ[idx[:, 0], idx[:, 1], idx[:, 2]] = False
            dist = np.minimum(ndimage.distance_transform_edt(occ) * res, trunc)
            self._field = ((trunc, res), lo, dist)
        _, lo, dist = self._field
        idx = np.floor((p - lo) / res + 0.5).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.array(dist.shape)), axis=-1)
        out = np.full(p.shape[:-1], trunc)
        ii = idx[inside]
        out[inside] = dist[ii[:, 0], ii[:, 1], ii[:, 2]]
        return out

    def o3d_cloud(self) -> Any:
        if self._o3d is None:
            import open3d as o3d

            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.points))
            pc.normals = o3d.utility.Vector3dVector(self.normals)
            self._o3d = pc
        return self._o3d


_CACHE: dict[int, _ModelData] = {}


def _model_data(model: ObjectModel) -> _ModelData:
    data = _CACHE.get(id(model))
    if data is None or data.model is not model:
        if len(_CACHE) > 64:
            _CACHE.clear()
        data = _CACHE[id(model)] = _ModelData(model)
    return data


def _inverse(T: NDArray[np.float64]) -> NDArray[np.float64]:
    R = T[..., :3, :3]
    out = np.zeros_like(T)
    out[..., :3, :3] = np.swapaxes(R, -1, -2)
    out[..., :3, 3] = -np.einsum("...ji,...j->...i", R, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


# --- scoring -----------------------------------------------------------------------------------
def score_pose(
    model: ObjectModel,
    points_camera: ArrayLike,
    T_camera_object: NDArray[np.float64],
    inlier_distance: float | NDArray[np.float64],
) -> tuple[float, float, NDArray[np.float64]]:
    """Fitness, inlier RMSE [m] and per-point distances (N,) [m] of view points (N, 3) to the
    posed model; ``inlier_distance`` [m] is one threshold or one per point (N,)."""
    data = _model_data(model)
    p = np.asarray(points_camera, dtype=float)
    Ti = _inverse(np.asarray(T_camera_object, dtype=float))
    d, _ = data.tree.query(p @ Ti[:3, :3].T + Ti[:3, 3])
    inl = d < inlier_distance
    fitness = float(inl.mean()) if len(d) else 0.0
    rmse = float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf")
    return fitness, rmse, d


def noise_sigma(z: ArrayLike, coeff: float) -> NDArray[np.float64]:
    """Stereo depth noise [m] at depth z [m]: ``sigma_z = coeff * z^2``, coeff = sigma_d / (f b)."""
    return coeff * np.asarray(z, dtype=float) ** 2


def _subsample(p: NDArray[np.float64], n: int, rng: np.random.Generator) -> NDArray[np.float64]:
    return p if len(p) <= n else p[rng.choice(len(p), n, replace=False)]


def _min_depth(frame: RGBDFrame, radius: int) -> NDArray[np.float32]:
    """(H, W) the nearest depth within ``radius`` px (NaN where none): a model edge a pixel
    off the silhouette does not count as hiding the background."""
    key = f"min_depth{radius}"
    out = frame._cache.get(key)
    if out is None:
        import cv2

        d = np.where(frame.valid, frame.depth, np.inf).astype(np.float32)
        k = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
        out = cv2.erode(d, k)
        out[~np.isfinite(out)] = np.nan
        frame._cache[key] = out
    return out  # type: ignore[return-value]


def _violations(
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    T: NDArray[np.float64],
    frame: RGBDFrame,
    margin: float,
    coeff: float = 0.0037,
) -> NDArray[np.float64]:
    """(K,) free-space violation of object-frame surface points (M, 3) under poses (K, 4, 4)."""
    K = frame.intrinsics
    pc = points @ np.swapaxes(T[:, :3, :3], 1, 2) + T[:, None, :3, 3]  # (K, M, 3)
    nc = normals @ np.swapaxes(T[:, :3, :3], 1, 2)
    z = pc[..., 2]
    vis = (np.einsum("kmi,kmi->km", nc, -pc) > 0) & (z > 1e-3)
    zs = np.where(vis, z, 1.0)
    u = np.round(K.fx * pc[..., 0] / zs + K.cx).astype(np.int64)
    v = np.round(K.fy * pc[..., 1] / zs + K.cy).astype(np.int64)
    inside = vis & (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
    near = _min_depth(frame, 2)
    z_obs = np.full(z.shape, np.nan, np.float32)
    z_obs[inside] = near[v[inside], u[inside]]
    ok = np.isfinite(z_obs)
    # stereo depth noise grows with z^2: allow 3 sigma of it on top
    tol = margin + 3.0 * noise_sigma(z, coeff)
    with np.errstate(invalid="ignore"):
        bad = ok & (z_obs > z + tol)
    return bad.sum(axis=1) / np.maximum(ok.sum(axis=1), 1)


def free_space_violation(
    model: ObjectModel,
    T_camera_object: NDArray[np.float64],
    frame: RGBDFrame,
    margin: float,
    noise_coeff: float = 0.0037,
) -> float:
    """Share of the posed model's camera-facing surface points behind which the frame sees
    something farther away (by more than ``margin`` [m] plus 3 sigma of stereo noise): the
    model would hide a surface that is seen, so the pose (or the identity) is wrong. Pixels
    without depth are not counted."""
    data = _model_data(model)
    T = np.asarray(T_camera_object, dtype=float).reshape(1, 4, 4)
    return float(_violations(data.points, data.normals, T, frame, margin, noise_coeff)[0])


# --- default recipe ----------------------------------------------------------------------------
def _plane_frame(plane: Plane, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """T_camera_plane: origin below the view's centroid on the plane, z = plane normal."""
    z = plane.n
    x = np.cross([0.0, 1.0, 0.0], z)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = plane.project(points.mean(axis=0))
    return T


def _plane_hypotheses(
    data: _ModelData, pts: NDArray[np.float64], plane: Plane, cfg: PoseConfig
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """(K, 4, 4) T_camera_object hypotheses on the support plane and (K,) the index of the
    resting pose each comes from."""
    T_cp = _plane_frame(plane, pts)
    q = (pts - T_cp[:3, 3]) @ T_cp[:3, :3]  # view in the plane frame
    cam = -T_cp[:3, 3] @ T_cp[:3, :3]  # camera centre in the plane frame
    sym = data.model.symmetry
    hyps = []
    for T_ro in data.stable_poses(cfg):
        steps = cfg.yaw_steps
        if sym.kind == "continuous" and abs((T_ro[:3, :3] @ np.asarray(sym.axis))[2]) > 0.98:
            steps = 1
        yaw = np.linspace(0.0, 2 * np.pi, steps, endpoint=False)
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.zeros((steps, 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
        R = Rz @ T_ro[:3, :3]  # (S, 3, 3) rotation object -> plane
        t = Rz @ T_ro[:3, 3]  # (S, 3)
        # camera-facing model points: n . (R^T (cam - t)) > n . p, one matmul for all yaws
        cam_obj = np.einsum("sji,sj->si", R, cam - t)  # (S, 3) camera in the object frame
        vis = (data.normals @ cam_obj.T).T > data.normal_dot
        w = vis / np.maximum(vis.sum(axis=1, keepdims=True), 1)
        vis_c = np.einsum("sij,sj->si", R, w @ data.points) + t
        T = np.tile(np.eye(4), (steps, 1, 1))
        T[:, :3, :3] = R
        T[:, :3, 3] = Rz @ T_ro[:3, 3]
        T[:, :2, 3] += q.mean(axis=0)[:2] - vis_c[:, :2]
        hyps.append(T_cp @ T)
    groups = np.concatenate([np.full(len(h), i) for i, h in enumerate(hyps)])
    return np.concatenate(hyps), groups


def _free_hypotheses(data: _ModelData, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.spatial.transform import Rotation

    def axes(p: NDArray[np.float64]) -> NDArray[np.float64]:
        _, _, vt = np.linalg.svd(p - p.mean(axis=0), full_matrices=False)
        R = vt.T
        return R * np.sign(np.linalg.det(R))

    G = Rotation.create_group("O").as_matrix()
    R = axes(pts) @ G @ axes(data.points).T
    T = np.tile(np.eye(4), (len(G), 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = pts.mean(axis=0) - R @ data.points.mean(axis=0)
    return T


def _estimate_default(
    data: _ModelData,
    pts: NDArray[np.float64],
    plane: Plane | None,
    cfg: PoseConfig,
    rng: np.random.Generator,
    frame: RGBDFrame | None,
) -> tuple[NDArray[np.float64] | None, str]:
    import open3d as o3d

    if plane is not None:
        hyps, groups = _plane_hypotheses(data, pts, plane, cfg)
    else:
        hyps = _free_hypotheses(data, pts)
        groups = np.arange(len(hyps))
    q = _subsample(pts, cfg.search_points, rng)
    Ti = _inverse(hyps)
    qo = q @ np.swapaxes(Ti[:, :3, :3], 1, 2) + Ti[:, None, :3, 3]
    cost = data.distance(qo, cfg.search_truncation, cfg.search_resolution).mean(axis=1)
    idx = rng.choice(len(data.points), min(200, len(data.points)), replace=False)
    sub_p, sub_n = data.points[idx], data.normals[idx]
    if frame is not None:  # visible-surface agreement: the model must not hide seen surfaces
        cost = cost + cfg.search_truncation * _violations(
            sub_p, sub_n, hyps, frame, cfg.free_space_margin, cfg.depth_noise_coeff
        )
    # refine the best hypothesis of each resting pose (diverse starts), best resting poses first
    order = np.argsort(cost)
    _, first = np.unique(groups[order], return_index=True)
    best = order[np.sort(first)][: cfg.refine_candidates]
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(_subsample(pts, cfg.icp_points, rng)))
    est = o3d.pipelines.registration.TransformationEstimationPointToPlane(
        o3d.pipelines.registration.TukeyLoss(k=cfg.tukey_k)
    )
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=cfg.icp_iterations)
    results = []
    for k in best:
        res = o3d.pipelines.registration.registration_icp(
            src, data.o3d_cloud(), cfg.icp_distance, Ti[k], est, crit
        )
        if res.fitness > 0:
            T = _inverse(np.asarray(res.transformation))
            viol = (
                0.0
                if frame is None
                else float(
                    _violations(
                        sub_p, sub_n, T[None], frame, cfg.free_space_margin, cfg.depth_noise_coeff
                    )[0]
                )
            )
            results.append((round(res.fitness, 2) - viol, -res.inlier_rmse, T))
    if not results:
        return None, (
            f"ICP found no model point within {cfg.icp_distance} m of the view from any "
            f"of {len(best)} starts: the view does not look like this object"
        )
    results.sort(key=lambda r: (r[0], r[1]), reverse=True)
    return results[0][2], "ok"


# --- thesis recipe -----------------------------------------------------------------------------
def _estimate_thesis(
    data: _ModelData, pts: NDArray[np.float64], cfg: PoseConfig, rng: np.random.Generator
) -> tuple[NDArray[np.float64] | None, str]:
    import open3d as o3d

    reg = o3d.pipelines.registration
    o3d.utility.random.seed(int(cfg.seed))
    src_full = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(data.points))
    tgt_full = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    best: tuple[float, NDArray[np.float64]] | None = None
    for voxel, dist in zip(cfg.voxel_sizes, cfg.max_correspondence):
        feats = []
        for pc in (src_full, tgt_full):
            down = pc.voxel_down_sample(voxel)
            down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
            param = o3d.geometry.KDTreeSearchParamHybrid(5 * voxel, 100)
            f = reg.compute_fpfh_feature(down, param)  # type: ignore[call-arg]
            feats.append((down, f))
        (sd, sf), (td, tf) = feats
        if len(sd.points) < 3 or len(td.points) < 3:
            continue
        res = reg.registration_ransac_based_on_feature_matching(
            sd,
            td,
            sf,
            tf,
            False,
            dist,
            reg.TransformationEstimationPointToPoint(False),
            3,
            [],
            reg.RANSACConvergenceCriteria(cfg.ransac_iterations, 0.999),
        )
        if res.fitness > 0 and (best is None or res.inlier_rmse < best[0]):
            best = (res.inlier_rmse, np.asarray(res.transformation))
    if best is None:
        return None, "RANSAC on FPFH features found no correspondence at any voxel size"
    T = best[1]
    for thr in cfg.icp_thresholds:
        res = reg.registration_icp(
            src_full, tgt_full, thr, T, reg.TransformationEstimationPointToPoint()
        )
        T = np.asarray(res.transformation)
    return T, "ok"


# --- entry point -------------------------------------------------------------------------------
def estimate_pose(
    model: ObjectModel,
    points_camera: ArrayLike,
    *,
    plane: Plane | None = None,
    config: PoseConfig | None = None,
    frame: RGBDFrame | None = None,
    camera_frame: str = "camera",
) -> PoseEstimate:
    """Estimate ``T_camera_object`` of ``model`` from its view (N, 3) [m], camera frame.

    Args:
        model: the object's model (points with outward normals, mesh for resting poses).
        points_camera: the object's cloud, outliers removed.
        plane: the support plane the object stands on (``default`` preset; optional).
        config: preset and thresholds (default: ``pose_preset("default")``).
        frame: the frame the view comes from; when given, a pose whose model would hide
            surfaces the camera sees (:func:`free_space_violation`) is rejected.
    """
    cfg = config or PoseConfig()
    t0 = time.perf_counter()
    if frame is not None:
        camera_frame = frame.frame
    pts = np.asarray(points_camera, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]

    def result(
        T: NDArray[np.float64] | None, fit: float, rmse: float, ok: bool, why: str
    ) -> PoseEstimate:
        tf = (
            None if T is None else RigidTransform.from_matrix_projected(T, camera_frame, model.name)
        )
        return PoseEstimate(
            tf, fit, rmse, ok, why, cfg.method, time.perf_counter() - t0, model.name
        )

    if len(pts) < cfg.min_points:
        return result(
            None,
            0.0,
            float("inf"),
            False,
            f"only {len(pts)} view points (need {cfg.min_points}): nothing to register",
        )
    rng = np.random.default_rng(cfg.seed)
    data = _model_data(model)
    if cfg.method == "thesis":
        T, why = _estimate_thesis(data, pts, cfg, rng)
    else:
        T, why = _estimate_default(data, pts, plane, cfg, rng, frame)
    if T is None or not np.all(np.isfinite(T)):
        return result(None, 0.0, float("inf"), False, why if T is None else "non-finite pose")
    sp = _subsample(pts, cfg.score_points, rng)
    sigma = noise_sigma(sp[:, 2], cfg.depth_noise_coeff)  # the sensor's noise widens the gates
    fit, rmse, _ = score_pose(model, sp, T, cfg.inlier_distance + 2.0 * sigma)
    max_rmse = cfg.max_rmse + float(np.median(sigma))
    problems = []
    if fit < cfg.min_fitness:
        problems.append(
            f"fitness {fit:.2f} < {cfg.min_fitness:.2f} (share of view points within "
            f"{1000 * cfg.inlier_distance:.0f} mm + 2 sigma of depth noise of the model)"
        )
    if rmse > max_rmse:
        problems.append(f"inlier RMSE {1000 * rmse:.1f} mm > {1000 * max_rmse:.1f} mm")
    if frame is not None:
        viol = free_space_violation(model, T, frame, cfg.free_space_margin, cfg.depth_noise_coeff)
        if viol > cfg.max_free_space_violation:
            problems.append(
                f"{100 * viol:.0f} % of the model's visible surface would hide surfaces the camera "
                f"sees behind it (max {100 * cfg.max_free_space_violation:.0f} %)"
            )
    if problems:
        return result(T, fit, rmse, False, "rejected: " + "; ".join(problems))
    return result(T, fit, rmse, True, "accepted")
