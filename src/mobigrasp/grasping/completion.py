"""The hidden side of an object seen once, completed by mirror symmetry and chosen by what the
camera saw.

After the idea of Bohg et al. 2011 ("Mind the Gap: Robotic Grasping under Incomplete
Observation", ICRA): many objects are symmetric about a vertical plane, and the plane that
makes a symmetric object of the observed cloud is constrained by visibility. The candidate
planes (:func:`mirror_candidates`) are vertical (they contain the support's normal), turned
by ``angles_deg`` about the viewing direction projected on the support, at offsets every
``offset_step`` behind the front of the observed footprint. Each candidate mirrors the whole
observed cloud; a mirrored point that lies in front of the measured depth at its pixel by more
than ``margin`` would have been seen, and is a *violation* (:class:`DepthView`). Of the planes
whose violation share (among the mirrored points with a measured depth) is at most
``max_violation``, :func:`complete_mirror` picks the deepest (the farthest behind the observed
points' centroid, then the lower share); with none consistent it completes nothing.

:func:`inside_footprint` keeps the unseen volume only where the completed object stands (its
top-view convex hull): the rest of what the camera could not see is taken as the table's
shadow. Used by :mod:`mobigrasp.grasping.partial`; see docs/grasping.md, "Grasps on unknown
objects".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError, cKDTree

from mobigrasp.config import bounds, validate
from mobigrasp.errors import ConfigError, GraspError

__all__ = [
    "Completion",
    "CompletionError",
    "DepthView",
    "MirrorConfig",
    "complete_mirror",
    "inside_footprint",
    "mirror_candidates",
    "rendered_view",
    "violation_shares",
]

FloatArray = NDArray[np.float64]


class CompletionError(GraspError, ValueError):
    """A depth view or a completion's input is unusable."""


@dataclass(frozen=True, kw_only=True)
class MirrorConfig:
    """Settings of the mirror completion (SI units).

    Attributes:
        angles_deg: [deg] turns of the candidate planes' normals about the support normal,
            from the viewing direction projected on the support.
        offset_step: [m] spacing of the candidate offsets along each plane's normal.
        extra_depth: [m] candidates reach this far behind the back of the observed footprint.
        margin: [m] a mirrored point counts as seen when it lies more than this in front of
            the measured depth (the depth noise and the voxel averaging's shift).
        max_violation: the largest share of violations a plane may have to be consistent.
        min_new: the fewest mirrored points, farther than ``new_distance`` from every observed
            point, a completion must add.
        new_distance: [m] a mirrored point nearer an observed one is dropped (already seen).
        window: [px] a mirrored point is a violation only when it lies in front of every
            measured depth within this many pixels of its own (:meth:`DepthView.
            nearest_within`): the silhouettes of stereo depth are a pixel or two off.
        footprint_margin: [m] the completed footprint is shrunk by this before the unseen
            volume is cut to it (the mirrored surface's points stay clear of its samples).
    """

    angles_deg: tuple[float, ...] = tuple(float(a) for a in range(-45, 46, 5))
    offset_step: float = field(default=0.004, metadata=bounds(5e-4, 0.05))
    extra_depth: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    margin: float = field(default=0.010, metadata=bounds(0.0, 0.1))
    max_violation: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    min_new: int = field(default=10, metadata=bounds(1, 1_000_000))
    new_distance: float = field(default=0.005, metadata=bounds(0.0, 0.05))
    window: int = field(default=2, metadata=bounds(0, 50))
    footprint_margin: float = field(default=0.003, metadata=bounds(-0.05, 0.05))

    def __post_init__(self) -> None:
        validate(self)
        bad = [a for a in self.angles_deg if not -90.0 < a < 90.0]
        if not self.angles_deg or bad:
            raise ConfigError(
                f"MirrorConfig.angles_deg must be at least one angle in (-90, 90) deg, got "
                f"{self.angles_deg}"
            )


@dataclass(frozen=True)
class DepthView:
    """A depth image and its pinhole: what the camera measured along each pixel's ray.

    Attributes:
        depth: (H, W) float [m] along the optical axis; NaN (or <= 0) where there is none.
        fx, fy, cx, cy: [px] the pinhole intrinsics (pixel centres at integer coordinates).
        R_camera_cloud: (3, 3) the rotation from the cloud's frame to the optical frame
            (identity when the cloud is in the camera frame).
        origin: (3,) [m] the optical centre in the cloud's frame.
    """

    depth: FloatArray
    fx: float
    fy: float
    cx: float
    cy: float
    R_camera_cloud: FloatArray = field(default_factory=lambda: np.eye(3))
    origin: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        D = np.array(self.depth, dtype=float, copy=True)
        if D.ndim != 2 or D.size == 0:
            raise CompletionError(f"a depth view's depth must be (H, W), got {D.shape}")
        D[~(D > 0.0) | ~np.isfinite(D)] = np.nan
        R = np.array(self.R_camera_cloud, dtype=float, copy=True)
        o = np.array(self.origin, dtype=float, copy=True).reshape(-1)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
            raise CompletionError(f"R_camera_cloud must be a (3, 3) rotation, got {R.tolist()}")
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise CompletionError(f"the view's origin must be finite (3,) [m], got {o.tolist()}")
        f = (self.fx, self.fy, self.cx, self.cy)
        if not all(math.isfinite(v) for v in f) or self.fx <= 0 or self.fy <= 0:
            raise CompletionError(f"the view's intrinsics (fx, fy, cx, cy) = {f} are unusable")
        for name, a in (("depth", D), ("R_camera_cloud", R), ("origin", o)):
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    def nearest_within(self, window: int) -> DepthView:
        """The same view with each measured pixel's depth replaced by the nearest measured
        depth within ``window`` pixels (a square of side ``2 window + 1``); pixels without a
        measurement stay without. So a point counts as hidden when some surface a few pixels
        beside it is in front of it: the silhouettes' registration error is forgiven."""
        if window <= 0:
            return self
        from scipy.ndimage import minimum_filter

        D = np.where(np.isnan(self.depth), np.inf, self.depth)
        near = minimum_filter(D, size=2 * window + 1, mode="nearest")
        near = np.where(np.isnan(self.depth), np.nan, near)
        return DepthView(near, self.fx, self.fy, self.cx, self.cy, self.R_camera_cloud, self.origin)

    def measured(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(z, D)``: each of ``points`` (K, 3) [m, cloud frame]'s depth along the optical
        axis, and the measured depth at its pixel (NaN off the image, behind the camera or
        where the image has none)."""
        q = (points - self.origin) @ self.R_camera_cloud.T
        z = q[:, 2]
        H, W = self.depth.shape
        D = np.full(len(q), np.nan)
        front = z > 1e-6
        zs = np.where(front, z, 1.0)
        u = np.rint(self.fx * q[:, 0] / zs + self.cx)
        v = np.rint(self.fy * q[:, 1] / zs + self.cy)
        ok = front & (u >= 0) & (u < W) & (v >= 0) & (v < H)
        D[ok] = self.depth[v[ok].astype(np.int64), u[ok].astype(np.int64)]
        return z, D


def rendered_view(
    points: ArrayLike,
    camera_origin: ArrayLike,
    plane: tuple[FloatArray, float],
    *,
    reach: float = 0.25,
) -> DepthView:
    """A :class:`DepthView` made from the observed cloud and the support plane, where no depth
    image came with the cloud: a virtual pinhole at ``camera_origin`` looking at the cloud's
    centroid, its pixels 1.5 times the cloud's point spacing; each pixel holds the nearest
    observed point (the holes between them closed over 3 x 3 pixels) or else the plane. So it
    says nothing of other objects that may hide the plane; ``reach`` [m] is how far around
    the cloud it spans."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    c = np.asarray(camera_origin, dtype=float).reshape(3)
    n, d = plane
    if len(P) < 2:
        raise CompletionError(f"a rendered view needs at least 2 points, got {len(P)}")
    z_axis = P.mean(axis=0) - c
    z_axis /= np.linalg.norm(z_axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z_axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x_axis = np.cross(helper, z_axis)
    x_axis /= np.linalg.norm(x_axis)
    R = np.stack([x_axis, np.cross(z_axis, x_axis), z_axis])  # rows: the view's axes
    q = (P - c) @ R.T
    if np.any(q[:, 2] <= 1e-6):
        raise CompletionError("the cloud must lie in front of the camera to render a view")
    spacing = float(np.median(cKDTree(P).query(P, k=2)[0][:, 1]))
    r = float(np.median(q[:, 2]))
    f = r / max(1.5 * spacing, 1e-4)
    a = q[:, :2] / q[:, 2:3]  # (N, 2) the normalised image coordinates
    lo, hi = a.min(axis=0) - reach / r, a.max(axis=0) + reach / r
    f = min(f, 2000.0 / float(np.max(hi - lo)))  # at most 2000 px a side
    W, H = (np.ceil((hi - lo) * f).astype(int) + 1).tolist()
    cx, cy = -lo[0] * f, -lo[1] * f
    uu, vv = np.meshgrid(np.arange(W), np.arange(H))
    rays = np.stack([(uu - cx) / f, (vv - cy) / f, np.ones_like(uu, dtype=float)], -1) @ R
    down = rays @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -(c @ n + d) / down
    table = np.where(t > 0.0, t, np.nan)  # the ray's z in the view is 1 per unit of t
    obj = np.full((H, W), np.inf)
    u = np.rint(a[:, 0] * f + cx).astype(np.int64)
    v = np.rint(a[:, 1] * f + cy).astype(np.int64)
    np.minimum.at(obj, (v, u), q[:, 2])
    from scipy.ndimage import binary_closing, minimum_filter

    # the holes between the points are filled (a closing), the silhouette is not grown
    filled = binary_closing(np.isfinite(obj), structure=np.ones((3, 3), dtype=bool))
    obj = np.where(np.isfinite(obj), obj, minimum_filter(obj, size=3, mode="nearest"))
    depth = np.where(filled & np.isfinite(obj), np.fmin(obj, table), table)
    return DepthView(depth, f, f, cx, cy, R, c)


@dataclass(frozen=True)
class Completion:
    """The mirrored side an observed cloud was completed with (the cloud's frame).

    Attributes:
        points, normals: (L, 3) [m] the mirrored points (those not already seen, and not in
            front of the measured depth) and their mirrored unit normals.
        normal, offset: the mirror plane ``normal . p = offset`` (normal horizontal, away from
            the camera) [m].
        angle_deg: [deg] its turn from the viewing direction projected on the support.
        depth: [m] how far the plane lies behind the observed points' centroid.
        violation: its share of mirrored points the camera would have seen.
        candidates: how many planes were scored, and how many of them were consistent.
    """

    points: FloatArray
    normals: FloatArray
    normal: FloatArray
    offset: float
    angle_deg: float
    depth: float
    violation: float
    candidates: tuple[int, int]


def mirror_candidates(
    points: FloatArray, camera: FloatArray, plane: tuple[FloatArray, float], cfg: MirrorConfig
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The candidate planes: ``(normals (A, 3), angles (A,) [deg], offsets (A, S) [m],
    depths (A, S) [m])``; plane ``(a, s)`` is ``normals[a] . p = offsets[a, s]``. Offsets run
    every ``offset_step`` from the front of the footprint along each normal to
    ``extra_depth`` behind its back (NaN pads the shorter rows); depth is the offset behind
    the points' centroid."""
    n = plane[0]
    flat = (points.mean(axis=0) - camera) - ((points.mean(axis=0) - camera) @ n) * n
    if np.linalg.norm(flat) < 1e-6:  # the camera straight above: start from any horizontal
        flat = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    v = flat / np.linalg.norm(flat)
    u = np.cross(n, v)
    ang = np.asarray(cfg.angles_deg, dtype=float)
    rad = np.radians(ang)
    M = np.cos(rad)[:, None] * v + np.sin(rad)[:, None] * u  # (A, 3)
    along = points @ M.T  # (N, A)
    front, back, mid = along.min(axis=0), along.max(axis=0), along.mean(axis=0)
    counts = np.ceil((back - front + cfg.extra_depth) / cfg.offset_step).astype(int)
    S = int(counts.max())
    k = np.arange(1, S + 1, dtype=float)
    offsets = front[:, None] + cfg.offset_step * k[None, :]
    offsets[k[None, :] > counts[:, None]] = np.nan
    return M, ang, offsets, offsets - mid[:, None]


def violation_shares(
    points: FloatArray, normals_m: FloatArray, offsets: FloatArray, view: DepthView, margin: float
) -> FloatArray:
    """(A, S) the share of each candidate's mirrored ``points`` (N, 3) that lie more than
    ``margin`` [m] in front of the measured depth (of those with one); NaN where the offset is
    NaN or no mirrored point has a measured depth."""
    A, S = offsets.shape
    out = np.full((A, S), np.nan)
    along = points @ normals_m.T  # (N, A)
    for a in range(A):  # one angle at a time bounds the memory to (S, N, 3)
        ok = np.isfinite(offsets[a])
        if not ok.any():
            continue
        s = offsets[a, ok]
        Q = points[None] + (2.0 * (s[:, None] - along[None, :, a]))[..., None] * normals_m[a]
        z, D = view.measured(Q.reshape(-1, 3))
        seen = np.isfinite(D).reshape(len(s), -1)
        bad = (seen & (z.reshape(len(s), -1) < D.reshape(len(s), -1) - margin)).sum(axis=1)
        total = seen.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[a, ok] = np.where(total > 0, bad / np.maximum(total, 1), np.nan)
    return out


def complete_mirror(
    points: ArrayLike,
    normals: ArrayLike,
    camera_origin: ArrayLike,
    plane: tuple[FloatArray, float],
    view: DepthView,
    config: MirrorConfig | None = None,
) -> Completion | None:
    """The observed cloud's mirrored side (see the module doc), or None when no candidate
    plane is consistent with ``view`` or none adds ``min_new`` points.

    Args:
        points, normals: (N, 3) the observed points [m] and their outward unit normals.
        camera_origin: (3,) [m] the optical centre, in the same frame.
        plane: the support ``(unit normal (3,), offset)``, the normal towards the camera.
        view: what the camera measured (:class:`DepthView`, or :func:`rendered_view`).
        config: :class:`MirrorConfig` (the defaults when None).
    """
    cfg = config if config is not None else MirrorConfig()
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    N = np.asarray(normals, dtype=float).reshape(-1, 3)
    if len(P) < 3 or N.shape != P.shape:
        raise CompletionError(
            f"a completion needs (N >= 3, 3) points and normals alike, got {P.shape} and {N.shape}"
        )
    camera = np.asarray(camera_origin, dtype=float).reshape(3)
    view = view.nearest_within(cfg.window)
    M, ang, offsets, depths = mirror_candidates(P, camera, plane, cfg)
    share = violation_shares(P, M, offsets, view, cfg.margin)
    ok = np.isfinite(share) & (share <= cfg.max_violation)
    tried, consistent = int(np.isfinite(offsets).sum()), int(ok.sum())
    if consistent == 0:
        return None
    a_idx, s_idx = np.nonzero(ok)
    # deepest first; then the lower share, then the smaller turn
    order = np.lexsort((np.abs(ang[a_idx]), share[a_idx, s_idx], -depths[a_idx, s_idx]))
    tree = cKDTree(P)
    for i in order[:8]:  # the deepest few, in case the deepest adds too little
        a, s = int(a_idx[i]), int(s_idx[i])
        m, off = M[a], float(offsets[a, s])
        Q = P + (2.0 * (off - P @ m))[:, None] * m
        NQ = N - 2.0 * (N @ m)[:, None] * m
        z, D = view.measured(Q)
        seen_before = np.isfinite(D) & (z < D - cfg.margin)
        far = tree.query(Q, distance_upper_bound=cfg.new_distance)[0] > cfg.new_distance
        keep = far & ~seen_before
        if int(keep.sum()) >= cfg.min_new:
            return Completion(
                Q[keep],
                NQ[keep],
                m,
                off,
                float(ang[a]),
                float(depths[a, s]),
                float(share[a, s]),
                (tried, consistent),
            )
    return None


def inside_footprint(
    samples: FloatArray, points: FloatArray, plane: tuple[FloatArray, float], margin: float
) -> NDArray[np.bool_]:
    """(K,) whether each of ``samples`` (K, 3) lies over the top-view convex hull of
    ``points`` (N, 3) on the support ``plane``, shrunk by ``margin`` [m]; all True when the
    hull is degenerate (a line of points: nothing is dropped)."""
    n = plane[0]
    x = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    B = np.stack([x, y], axis=1)  # (3, 2): top-view coordinates
    if len(samples) == 0:
        return np.zeros(0, dtype=bool)
    try:
        hull = ConvexHull(points @ B)
    except (QhullError, ValueError):
        return np.ones(len(samples), dtype=bool)
    eq = hull.equations  # (F, 3): a . xy + b <= 0 inside, (a unit)
    return np.all((samples @ B) @ eq[:, :2].T + eq[:, 2] <= -margin, axis=1)
