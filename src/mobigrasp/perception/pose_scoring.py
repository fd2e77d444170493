"""Per-model caches (k-d tree, distance field, resting poses) and the checks every pose goes
through: distance of the view to the posed model, and free-space violation."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.pose_config import PoseConfig

__all__ = ["free_space_violation", "noise_sigma", "score_pose"]


# --- model caches ------------------------------------------------------------------------------
class _ModelData:
    def __init__(self, model: ObjectModel) -> None:
        from scipy.spatial import cKDTree

        self.model = model
        self.points = np.array(model.points, dtype=float)
        self.normals = np.array(model.normals, dtype=float)
        self.tree = cKDTree(self.points)
        self.normal_dot = np.einsum("ij,ij->i", self.normals, self.points)  # (N,) n . p
        # a fixed, spread subset (at most 500 points) for the coarse search's visible centroids
        self.sparse = np.random.default_rng(0).permutation(len(self.points))[:500]
        self._stable: NDArray[np.float64] | None = None
        self._o3d: Any = None
        self._field: Any = None
        self._flips: NDArray[np.float64] | None = None

    @property
    def flips(self) -> NDArray[np.float64]:
        """(K, 4, 4) T_object_flipped: half turns about the model's bounding-box axes through
        its centre, those not already in its symmetry group (K <= 3). A partial view of a
        nearly symmetric object (a scanned box) fits each of them almost as well."""
        if self._flips is None:
            lo, hi = self.points.min(axis=0), self.points.max(axis=0)
            c = 0.5 * (lo + hi)
            sym = self.model.symmetry.rotation_set()
            out = []
            for axis in range(3):
                R = -np.eye(3)
                R[axis, axis] = 1.0  # the half turn about this axis
                if np.einsum("ij,kij->k", R, sym).max() > 3.0 - 1e-6:
                    continue  # a symmetry of the model: the same pose
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = R, c - R @ c
                out.append(T)
            self._flips = np.stack(out) if out else np.zeros((0, 4, 4))
        return self._flips

    def stable_poses(self, cfg: PoseConfig) -> NDArray[np.float64]:
        """(K, 4, 4) T_rest_object: the model resting on z = 0 of a plane frame, z up; those
        of probability ``min_stable_probability`` or more, at most ``max_stable_poses`` (the
        model's stored resting poses, see :mod:`mobigrasp.objects.resting`).

        A finely faceted round side splits one way of lying into many facet poses, each too
        unlikely on its own (a puck's 64 rim facets, 0.6 % each, 38 % together): the most
        probable pose of each such group of alike poses (:func:`_alike_groups`) whose total
        passes ``min_stable_probability`` is added when no member passes alone, within
        ``max_stable_poses``. Without it a puck standing on its rim was never posed."""
        if self._stable is None:
            rest = self.model.rest_poses()
            keep = np.flatnonzero(rest.prob >= cfg.min_stable_probability)[: cfg.max_stable_poses]
            if len(keep) == 0:  # none likely enough: the six box faces, as for a flat hull
                from mobigrasp.objects.resting import box_face_poses

                self._stable = box_face_poses(self.points)
            else:
                kept = set(keep.tolist())
                extra = [
                    g[0]
                    for g in _alike_groups(self.points, rest.T, rest.prob)
                    if not kept.intersection(g)
                    and float(rest.prob[g].sum()) >= cfg.min_stable_probability
                ]
                keep = np.concatenate([keep, extra])[: cfg.max_stable_poses].astype(np.int64)
                self._stable = rest.T[keep]
        return self._stable

    def _distance_field(self, trunc: float, res: float) -> tuple[Any, ...]:
        """(lo, dist): the truncated distance to the model surface on a grid of voxel ``res``
        [m] from corner ``lo`` (3,); cached."""
        if self._field is None or self._field[0] != (trunc, res):
            from scipy import ndimage

            lo = self.points.min(axis=0) - trunc - res
            shape = np.ceil((self.points.max(axis=0) + trunc + res - lo) / res).astype(int) + 1
            occ = np.ones(shape, bool)
            idx = np.floor((self.points - lo) / res + 0.5).astype(int)
            occ[idx[:, 0], idx[:, 1], idx[:, 2]] = False
            dist = np.minimum(ndimage.distance_transform_edt(occ) * res, trunc)
            self._field = ((trunc, res), lo, dist)
        return self._field[1:]  # type: ignore[no-any-return]

    def _voxels(self, p: NDArray[np.float64], trunc: float, res: float) -> NDArray[np.int64]:
        """Flat indices (...,) of the voxels nearest to points (..., 3); points outside the
        grid take its border voxels, which lie ``trunc`` beyond the model (distance trunc)."""
        lo, dist = self._distance_field(trunc, res)
        shape = np.array(dist.shape)
        idx = np.clip(np.floor((p - lo) / res + 0.5).astype(np.int64), 0, shape - 1)
        return idx @ np.array([shape[1] * shape[2], shape[2], 1])  # type: ignore[no-any-return]

    def distance(self, p: NDArray[np.float64], trunc: float, res: float) -> NDArray[np.float64]:
        """Distances (...,) [m] of object-frame points (..., 3) to the model surface, truncated
        at ``trunc``, looked up in a cached distance field of voxel ``res``."""
        _, dist = self._distance_field(trunc, res)
        return dist.ravel()[self._voxels(p, trunc, res)]  # type: ignore[no-any-return]

    def o3d_cloud(self, max_points: int) -> Any:
        """The model's points with normals as an Open3D cloud, at most ``max_points`` of them
        (a fixed random subset: Open3D's ICP builds its k-d tree of the target every call)."""
        if self._o3d is None or self._o3d[0] != max_points:
            import open3d as o3d

            idx = np.random.default_rng(0).permutation(len(self.points))[:max_points]
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.points[idx]))
            pc.normals = o3d.utility.Vector3dVector(self.normals[idx])
            self._o3d = (max_points, pc)
        return self._o3d[1]


def _alike_groups(
    points: NDArray[np.float64], T: NDArray[np.float64], prob: NDArray[np.float64]
) -> list[list[int]]:
    """Indices of the resting poses T (K, 4, 4) grouped by how the model (points (N, 3), object
    frame) rests in them, most probable first in each group and groups in that order: alike
    when the height, the footprint's principal extents and the 10/25/50/75/90 % quantiles of
    the points' heights agree within 2 mm + 2 % (a signature that no turn about the vertical
    changes)."""
    sig = []
    for Tk in T:
        q = points @ Tk[:3, :3].T + Tk[:3, 3]
        z = q[:, 2] - q[:, 2].min()
        f = q[:, :2] - q[:, :2].mean(axis=0)
        _, _, vt = np.linalg.svd(f, full_matrices=False)
        e = np.sort(np.ptp(f @ vt.T, axis=0))[::-1]
        sig.append(np.concatenate([[z.max()], e, np.percentile(z, [10, 25, 50, 75, 90])]))
    groups: list[list[int]] = []
    for i in np.argsort(-prob, kind="stable").tolist():
        for g in groups:
            ref = sig[g[0]]
            if np.all(np.abs(sig[i] - ref) < 0.002 + 0.02 * np.abs(ref)):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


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


def _regular(p: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """At most ``n`` of the points, evenly spaced in their order (no seed: the same view always
    gives the same subsample)."""
    return p if len(p) <= n else p[np.linspace(0, len(p) - 1, n).astype(np.int64)]


def _min_depth(frame: RGBDFrame, radius: int) -> NDArray[np.float32]:
    """(H, W) the nearest depth within ``radius`` px (NaN where none): a model edge a pixel
    off the silhouette does not count as hiding the background."""
    key = f"min_depth{radius}"
    out = frame._cache.get(key)
    if out is None:
        import cv2

        d = np.where(frame.valid, frame.depth, np.inf).astype(np.float32)
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
        out = cv2.erode(d, k)
        out[~np.isfinite(out)] = np.nan
        frame._cache[key] = out
    return out  # type: ignore[return-value]


def _min_depth_at(
    frame: RGBDFrame, radius: int, v: NDArray[np.int64], u: NDArray[np.int64]
) -> NDArray[np.float32]:
    """:func:`_min_depth` at pixels (v, u) (inside the image), computed only on their bounding
    box padded by ``radius`` (the same values: the filter reaches ``radius`` px), unless the
    frame already holds the whole image's."""
    full = frame._cache.get(f"min_depth{radius}")
    if full is not None:
        return full[v, u]  # type: ignore[index]
    if len(v) == 0:
        return np.zeros(0, np.float32)
    import cv2

    H, W = frame.shape
    v0, v1 = max(int(v.min()) - radius, 0), min(int(v.max()) + radius + 1, H)
    u0, u1 = max(int(u.min()) - radius, 0), min(int(u.max()) + radius + 1, W)
    d = np.where(frame.valid[v0:v1, u0:u1], frame.depth[v0:v1, u0:u1], np.inf)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    out: NDArray[np.float32] = np.asarray(cv2.erode(d.astype(np.float32), k), np.float32)
    near = out[v - v0, u - u0]
    near[~np.isfinite(near)] = np.nan
    return near


#: the lateral search radius [px] is at least this and at most ``_MAX_RADIUS``
_MIN_RADIUS, _MAX_RADIUS = 2, 8


def _violations(
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    T: NDArray[np.float64],
    frame: RGBDFrame,
    margin: float,
    coeff: float = 0.0037,
) -> NDArray[np.float64]:
    """(K,) free-space violation of object-frame surface points (M, 3) under poses (K, 4, 4).

    A camera-facing model point violates when the nearest depth the frame sees within
    ``margin`` [m] of it sideways (the radius in pixels at its depth, 2-8 px) lies more than
    ``margin`` plus 3 sigma of stereo noise behind it. Each point counts with its projected
    area (the cosine between its normal and the view ray), so the share is one of the image
    area the model would cover: faces seen at a grazing angle, a few pixels wide and the first
    to lose their depth at the silhouette, cannot reject a pose that is a pixel off.
    """
    K = frame.intrinsics
    # float32 throughout: millimetres at a few metres, and half the memory traffic
    Rt = np.swapaxes(T[:, :3, :3], 1, 2).astype(np.float32)
    pc = points.astype(np.float32) @ Rt + T[:, None, :3, 3].astype(np.float32)  # (K, M, 3)
    nc = normals.astype(np.float32) @ Rt
    x, y, z = pc[..., 0], pc[..., 1], pc[..., 2]
    cos = -(nc[..., 0] * x + nc[..., 1] * y + nc[..., 2] * z) / np.sqrt(x * x + y * y + z * z)
    vis = (cos > 0) & (z > 1e-3)
    zs = np.where(vis, z, np.float32(1.0))
    u = np.rint(np.float32(K.fx) * x / zs + np.float32(K.cx)).astype(np.int32)
    v = np.rint(np.float32(K.fy) * y / zs + np.float32(K.cy)).astype(np.int32)
    inside = vis & (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
    # one radius per pose, from the mean depth of its visible points
    n_in = inside.sum(axis=1)
    z_mean = np.where(n_in > 0, (z * inside).sum(axis=1) / np.maximum(n_in, 1), 1.0)
    radius = np.clip(np.ceil(K.fx * margin / z_mean), _MIN_RADIUS, _MAX_RADIUS).astype(int)
    z_obs = np.full(z.shape, np.nan, np.float32)
    for r in np.unique(radius):
        sel = inside & (radius == r)[:, None]
        z_obs[sel] = _min_depth_at(frame, int(r), v[sel], u[sel])
    ok = np.isfinite(z_obs)
    # stereo depth noise grows with z^2: allow 3 sigma of it on top
    tol = margin + 3.0 * noise_sigma(z, coeff)
    with np.errstate(invalid="ignore"):
        bad = ok & (z_obs > z + tol)
    w = np.where(ok, np.maximum(cos, 0.0), 0.0)
    return (w * bad).sum(axis=1) / np.maximum(w.sum(axis=1), 1e-12)


def free_space_violation(
    model: ObjectModel,
    T_camera_object: NDArray[np.float64],
    frame: RGBDFrame,
    margin: float,
    noise_coeff: float = 0.0037,
) -> float:
    """Share of the posed model's camera-facing surface (by projected area) behind which the
    frame sees something farther away (by more than ``margin`` [m] plus 3 sigma of stereo
    noise, nothing nearer within ``margin`` sideways): the model would hide a surface that is
    seen, so the pose (or the identity) is wrong. Pixels without depth are not counted."""
    data = _model_data(model)
    T = np.asarray(T_camera_object, dtype=float).reshape(1, 4, 4)
    return float(_violations(data.points, data.normals, T, frame, margin, noise_coeff)[0])
