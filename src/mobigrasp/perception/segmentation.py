"""Segmentation: object masks from an RGB-D frame, behind one interface (:class:`Segmenter`).

The default :class:`TabletopSegmenter` is unsupervised: it fits the support plane to the
organized cloud on a subsampled image grid (vectorised RANSAC + least-squares refinement), keeps
the pixels above the plane within a height band, breaks them at depth discontinuities (the
occluding object's edge cells still count for its size), labels
connected components on the grid, and brings each component back to full resolution with its
small holes (missing stereo depth) filled by morphology.

Objects lower than the height band's floor (a 2 cm tool in about 1 cm of stereo noise at 2 m)
are found on the heights of each grid cell's mean depth (``low_objects``): a cell rises when
its height exceeds ``noise_sigmas`` times the spread of the support cells' such heights,
measured in each frame per metre of depth (half as many where its colour is not the
support's), so the threshold follows the sensor's noise rather than a fixed height; a sample
over ``min_height`` whose block stays under two such spreads is that pixel's noise. A low
component's full-resolution mask holds the pixels whose height, of depth averaged over a
window of a grid cell's size, reaches ``edge_fraction`` of the component's (half that where
the colour differs): under the half height where a box-filtered step has its edge, so that
the sides seen below its top count too. Low components of the support's colour stay depth
noise (``colour``) unless ``low_by_depth``. What stands on the support stands over its wide
areas (``min_region_fraction``): a robot's link crossing the table's height beside it is none.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from mobigrasp.config import bounds, choices
from mobigrasp.errors import PerceptionError
from mobigrasp.perception.depth_check import MIN_PLAUSIBLE_DEPTH, describe_depth
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.intrinsics import CameraIntrinsics

__all__ = [
    "Plane",
    "Segment",
    "Segmenter",
    "TabletopConfig",
    "TabletopSegmenter",
    "fit_support_plane",
]


@dataclass(frozen=True)
class Plane:
    """A plane ``normal . p + offset = 0`` in the camera frame, normal (3,) unit, pointing to the
    camera side (``height(p) > 0`` above the table). ``inlier_fraction`` of the fitted points."""

    normal: tuple[float, float, float]
    offset: float
    inlier_fraction: float = 1.0

    @property
    def n(self) -> NDArray[np.float64]:
        return np.asarray(self.normal, dtype=float)

    def height(self, points: NDArray[np.floating]) -> NDArray[np.float64]:
        """Signed distances [m] of points (..., 3) above the plane."""
        return np.asarray(points, dtype=float) @ self.n + self.offset

    def axes(self) -> NDArray[np.float64]:
        """(3, 3) the plane's axes in the camera frame as columns: x and y in the plane (x
        perpendicular to the camera's y axis where it can be), z the normal."""
        z = self.n
        x = np.cross([0.0, 1.0, 0.0], z)
        if np.linalg.norm(x) < 1e-6:
            x = np.cross([1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        return np.stack([x, np.cross(z, x), z], axis=1)

    def project(self, points: NDArray[np.floating]) -> NDArray[np.float64]:
        """Orthogonal projections (..., 3) [m] of the points onto the plane."""
        p = np.asarray(points, dtype=float)
        return p - self.height(p)[..., None] * self.n


@dataclass(frozen=True)
class Segment:
    """One object hypothesis in an image.

    Attributes:
        mask: (H, W) bool, full image resolution.
        score: confidence in [0, 1].
        label: ``object`` before identification, then a library name or ``unknown``.
        bbox: (u0, v0, u1, v1) [px], inclusive-exclusive pixel box of the mask.
        plane: the support plane the object stands on (camera frame), if known.
    """

    mask: NDArray[np.bool_]
    score: float
    label: str = "object"
    bbox: tuple[int, int, int, int] = (0, 0, 0, 0)
    plane: Plane | None = None

    def __post_init__(self) -> None:
        m = np.array(self.mask, dtype=bool, copy=True)
        if m.ndim != 2:
            raise PerceptionError(f"a segment mask is (H, W), got {m.shape}")
        m.flags.writeable = False
        object.__setattr__(self, "mask", m)
        if self.bbox == (0, 0, 0, 0) and m.any():
            rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
            bb = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
            object.__setattr__(self, "bbox", bb)

    @property
    def area(self) -> int:
        return int(self.mask.sum())

    def with_label(self, label: str, score: float | None = None) -> Segment:
        return Segment(
            self.mask, self.score if score is None else score, label, self.bbox, self.plane
        )


class Segmenter(Protocol):
    """Anything that turns a frame into object segments."""

    def segment(self, frame: RGBDFrame) -> list[Segment]: ...


@dataclass(frozen=True)
class TabletopConfig:
    """Parameters of :class:`TabletopSegmenter` (lengths in metres, areas in full-res pixels)."""

    stride: int = field(default=0, metadata=bounds(0, 16))  # 0: auto (grid of ~320 columns)
    plane_threshold: float = field(default=0.012, metadata=bounds(1e-4, 0.2))
    ransac_iterations: int = field(default=256, metadata=bounds(8, 10000))
    ransac_sample: int = field(default=1000, metadata=bounds(100, 10**6))
    plane_points: int = field(default=20000, metadata=bounds(100, 10**8))  # of the grid, at most
    min_plane_fraction: float = field(default=0.15, metadata=bounds(0.0, 1.0))
    max_tilt_deg: float = field(default=80.0, metadata=bounds(0.0, 90.0))
    max_up_deg: float = field(default=15.0, metadata=bounds(0.0, 90.0))
    prior: Literal["upright", "none"] = field(
        default="upright", metadata=choices("upright", "none")
    )
    support: Literal["highest", "dominant"] = field(
        default="highest", metadata=choices("highest", "dominant")
    )
    min_support_fraction: float = field(default=0.01, metadata=bounds(0.0, 1.0))
    min_camera_clearance: float = field(default=0.05, metadata=bounds(0.0, 10.0))
    min_support_rise: float = field(default=0.1, metadata=bounds(0.0, 10.0))
    min_support_extent: float = field(default=0.4, metadata=bounds(0.0, 100.0))
    max_parallel_deg: float = field(default=10.0, metadata=bounds(0.0, 90.0))
    min_height: float = field(default=0.015, metadata=bounds(0.0, 1.0))
    max_height: float = field(default=0.45, metadata=bounds(0.0, 5.0))
    max_depth: float = field(default=4.0, metadata=bounds(0.1, 50.0))
    depth_jump: float = field(default=0.04, metadata=bounds(0.001, 1.0))  # relative to depth
    max_base_height: float = field(default=0.06, metadata=bounds(0.0, 1.0))
    support_cell: float = field(default=0.04, metadata=bounds(1e-3, 1.0))
    attach_distance: float = field(default=0.15, metadata=bounds(0.0, 2.0))
    min_base_fraction: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    # what stands over the support stands over its areas (support_cell grid) holding at least
    # this share of the largest one's cells; 0: over any point at its height (a robot's link
    # passing the table's height beside it)
    min_region_fraction: float = field(default=0.1, metadata=bounds(0.0, 1.0))
    max_footprint: float = field(default=0.6, metadata=bounds(0.05, 100.0))
    # colour: low components (under table_like_height) of the support's colour (robust Lab
    # statistics of the plane's cells, lightness weighted half: shadows) are depth noise
    colour: bool = True
    colour_sigmas: float = field(default=6.0, metadata=bounds(0.5, 100.0))
    table_like_height: float = field(default=0.025, metadata=bounds(0.0, 1.0))
    # low objects (module doc); low_objects = false (and min_region_fraction = 0) is the
    # segmenter before them. A grid cell's height is that of its block's mean depth; it rises
    # above noise_sigmas robust standard deviations of the support cells' such heights (per
    # metre of depth, in each frame; half as many where its colour is not the support's) and
    # low_min_height [m]; a sample over min_height whose block is under 2 of them is noise. A
    # component whose 75th percentile of them is under low_object_height [m] and most of
    # whose cells rise is low: its mask's edge is where depth averaged over 2 (s // 2) + 1
    # pixels square (grid stride s) reaches edge_fraction of that height and edge_sigmas
    # noise sigmas (half that where the colour is not the support's), and a depth step whose
    # near side is such a cell does not break it. low_by_depth: a low component of the
    # support's colour is an object when over half of its cells rise (right for uncorrelated
    # noise, the simulation's; a stereo matcher's blobs on a plain table would pass as well)
    low_objects: bool = True
    noise_sigmas: float = field(default=4.0, metadata=bounds(1.0, 100.0))
    low_min_height: float = field(default=0.006, metadata=bounds(0.0, 1.0))
    low_object_height: float = field(default=0.045, metadata=bounds(0.0, 1.0))
    edge_fraction: float = field(default=0.25, metadata=bounds(0.05, 0.95))
    edge_sigmas: float = field(default=3.0, metadata=bounds(0.0, 100.0))
    low_by_depth: bool = False
    min_area: int = field(default=400, metadata=bounds(1, 10**8))
    close_px: int = field(default=5, metadata=bounds(0, 50))
    seed: int = 0


def _grid_stride(cfg: TabletopConfig, width: int) -> int:
    return cfg.stride if cfg.stride > 0 else max(1, round(width / 320))


def _ransac_plane(
    p: NDArray[np.float64],
    cfg: TabletopConfig,
    rng: np.random.Generator,
    cone: tuple[NDArray[np.float64], float] | None = None,
) -> tuple[NDArray[np.float64], float] | None:
    """Best plane (normal (3,), offset) of points (N, 3) facing the camera; with ``cone``
    (axis (3,) unit, cos_min) only hypotheses whose normal towards the camera is within the
    cone (``n . axis >= cos_min``) count. None when no hypothesis qualifies."""
    if len(p) < 3:
        return None
    sub = p[rng.integers(0, len(p), min(cfg.ransac_sample, len(p)))]
    tri = sub[rng.integers(0, len(sub), size=(cfg.ransac_iterations, 3))]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-9
    n = n[ok] / norm[ok, None]
    t0 = tri[ok, 0]
    ray = t0 / np.linalg.norm(t0, axis=1, keepdims=True)
    facing = np.einsum("ij,ij->i", n, ray)
    keep = np.abs(facing) >= np.cos(np.radians(cfg.max_tilt_deg))
    if cone is not None:  # the normal's camera side (-ray) against the cone's axis
        keep &= -np.sign(facing) * (n @ cone[0]) >= cone[1]
    n, t0 = n[keep], t0[keep]
    if len(n) == 0:
        return None
    d = -np.einsum("ij,ij->i", n, t0)
    # all hypotheses scored at once; broadcast in float32 rather than a skinny (M, 3) @ (3, K)
    # product, which multithreaded BLAS runs slower than this
    s32, n32 = sub.astype(np.float32), n.astype(np.float32)
    dist = s32[:, 0:1] * n32[:, 0] + s32[:, 1:2] * n32[:, 1] + s32[:, 2:3] * n32[:, 2]
    dist += d.astype(np.float32)
    counts = (np.abs(dist) < cfg.plane_threshold).sum(axis=0)
    best = int(np.argmax(counts))
    nb, db = n[best], float(d[best])
    ref = (
        p if len(p) <= 4 * cfg.ransac_sample else p[rng.integers(0, len(p), 4 * cfg.ransac_sample)]
    )
    for _ in range(2):  # least-squares refinement on the inliers (of a larger subsample)
        inl = ref[np.abs(ref @ nb + db) < cfg.plane_threshold]
        if len(inl) < 3:
            break
        c = inl.mean(axis=0)
        nb = np.linalg.svd(inl - c, full_matrices=False)[2][2]
        db = -float(nb @ c)
    if db < 0:  # the camera (origin) must be above the plane: height(0) = d > 0
        nb, db = -nb, -db
    return nb, db


def _highest_parallel(
    p: NDArray[np.float64],
    n0: NDArray[np.float64],
    d0: float,
    best: tuple[NDArray[np.float64], float, float],
    cfg: TabletopConfig,
) -> tuple[NDArray[np.float64], float, float]:
    """The highest plane parallel to (n0, d0) and above it by ``min_support_rise``, holding
    ``min_support_fraction`` of the points and ``min_support_extent`` across; ``best`` when none.

    Parallel planes differ only in offset, so they are peaks of the histogram of heights over
    the dominant plane (one pass, no RANSAC); each peak is refined by least squares."""
    h = p @ n0 + d0
    # above the dominant plane, and below the camera (h(0) = d0) by a clearance: the camera
    # sees a support's top, never the underside of a board above it
    up = (h > cfg.min_support_rise) & (h < d0 - cfg.min_camera_clearance)
    if not up.any():
        return best
    w = cfg.plane_threshold
    bins = np.floor(h[up] / w).astype(np.int64)
    counts = np.bincount(bins)
    # a plane's inliers span +-threshold: sum each bin with its neighbours
    smooth = counts + np.r_[counts[1:], 0] + np.r_[0, counts[:-1]]
    need = cfg.min_support_fraction * len(p)
    for b in np.flatnonzero(smooth >= need)[::-1]:  # highest first
        if smooth[b] < smooth[max(b - 3, 0) : b + 4].max():
            continue  # not the peak of its surface: the noisy flank of a larger one nearby
        sel = p[up][np.abs(h[up] - (b + 0.5) * w) < 1.5 * w]
        c = sel.mean(axis=0)
        n = np.linalg.svd(sel - c, full_matrices=False)[2][2]
        if n @ n0 < 0:
            n = -n
        d = -float(n @ c)
        if abs(float(n @ n0)) < np.cos(np.radians(cfg.max_parallel_deg)):
            continue
        inl = np.abs(p @ n + d) < w
        f = float(inl.mean())
        if f >= cfg.min_support_fraction and _wide_region(p[inl], Plane(tuple(n), d), cfg):
            return n, d, f  # a support is wide: a box's top, or several at one height, is not
    return best


def _wide_region(q: NDArray[np.float64], plane: Plane, cfg: TabletopConfig) -> bool:
    """True when the points ``q`` (N, 3) of ``plane`` hold one connected area (on a grid of
    ``support_cell``, gaps of one cell closed, then eroded by one cell) at least
    ``min_support_extent`` across: the tops of objects of one height are many small areas, the
    slice of a wall at that height is a line (eroded away), a table one wide area."""
    from scipy import ndimage

    ij = np.floor(q @ plane.axes()[:, :2] / cfg.support_cell).astype(np.int64)
    ij -= ij.min(axis=0) - 1
    grid = np.zeros(ij.max(axis=0) + 2, bool)
    grid[ij[:, 0], ij[:, 1]] = True
    square = np.ones((3, 3), bool)
    grid = ndimage.binary_erosion(ndimage.binary_closing(grid, square), square)
    labels, k = ndimage.label(grid, square)
    if k == 0:
        return False
    sizes = np.bincount(labels.ravel())[1:]
    cells = np.argwhere(labels == int(np.argmax(sizes)) + 1)
    ext = (cells.max(axis=0) - cells.min(axis=0) + 3) * cfg.support_cell  # the eroded rim back
    return bool(np.linalg.norm(ext) >= cfg.min_support_extent)


def _up_cone(
    up: NDArray[np.floating] | None, cfg: TabletopConfig
) -> tuple[NDArray[np.float64], float] | None:
    """The cone a support's normal must lie in: within ``max_up_deg`` of ``up`` when gravity
    is known; pointing up in the image (more than 5 deg above the optical plane) with the
    ``upright`` prior; None for no constraint."""
    if up is not None:
        u = np.asarray(up, dtype=np.float64).reshape(3)
        norm = float(np.linalg.norm(u))
        if not np.isfinite(norm) or abs(norm - 1.0) > 1e-3:
            raise PerceptionError(f"up must be a unit 3-vector in the camera frame, got {u}")
        return u / norm, float(np.cos(np.radians(cfg.max_up_deg)))
    if cfg.prior == "upright":
        return np.array([0.0, -1.0, 0.0]), float(np.sin(np.radians(5.0)))
    return None


def fit_support_plane(
    points: NDArray[np.floating],
    cfg: TabletopConfig | None = None,
    up: NDArray[np.floating] | None = None,
) -> Plane:
    """Fit the support plane facing the camera to points (N, 3) [m] (NaN rows ignored).

    Vectorised RANSAC: all hypotheses are scored at once on a random subsample, the best is
    refined by least squares on its inliers. Planes seen edge-on (tilt over ``max_tilt_deg``
    between normal and viewing ray) are not support planes. A support is horizontal:

    - ``up`` (3,) [unit, camera frame; minus gravity, from the cell's calibration, the
      camera's IMU or the user] known: only planes within ``max_up_deg`` of it count;
    - unknown, with the ``upright`` prior: planes that face up in the image (a camera that is
      not rolled far) are preferred; when none of them holds the share of the points below,
      any plane counts (a camera looking straight down; ``prior = "none"``: any plane from
      the start).

    The vertical front of a counter or a shelf's back panel is then never the support. The
    dominant plane must hold ``min_plane_fraction`` of the points (``min_support_fraction``
    when the support is constrained to be horizontal), else PerceptionError. With
    ``support="highest"``, planes parallel to it, higher (a table above the floor) and below
    the camera, holding ``min_support_fraction`` of the points and ``min_support_extent``
    across, are looked for among the rest, and the highest one is the support.
    """
    cfg = cfg or TabletopConfig()
    p = np.asarray(points, dtype=np.float64)
    z = p[..., 2] if p.shape[-1:] == (3,) else p.reshape(-1, 3)[:, 2]
    p = p.reshape(-1, 3)
    if len(p) > cfg.plane_points:  # a regular subsample: the fit's statistics are relative
        p = p[:: -(-len(p) // cfg.plane_points)]
    p = p[np.all(np.isfinite(p), axis=1) & (p[:, 2] < cfg.max_depth)]
    if len(p) < 50:
        seen = describe_depth(z, max_depth=cfg.max_depth) or "too few points"
        raise PerceptionError(
            f"only {len(p)} points with depth under max_depth {cfg.max_depth:g} m: cannot fit "
            f"a support plane; {seen}"
        )
    rng = np.random.default_rng(cfg.seed)
    cone = _up_cone(up, cfg)
    first = _ransac_plane(p, cfg, rng, cone)
    need = cfg.min_plane_fraction
    if cone is not None:
        need = min(need, max(cfg.min_support_fraction, 0.02))
        frac = 0.0 if first is None else _inlier_fraction(p, *first, cfg)
        if up is None and frac < need:  # the prior is a preference (a camera looking down)
            first, need = _ransac_plane(p, cfg, rng), cfg.min_plane_fraction
    if first is None:
        why = (
            f"no plane within {cfg.max_up_deg:g} deg of horizontal (up = {np.round(up, 3)})"
            if up is not None
            else "every plane hypothesis is seen edge-on"
        )
        raise PerceptionError(f"no support plane: {why}")
    nb, db = first
    frac = _inlier_fraction(p, nb, db, cfg)
    if frac < need:
        raise PerceptionError(
            f"no support plane: the best plane holds {100 * frac:.1f} % of the points (need "
            f"{100 * need:.0f} %); is a table in view?"
        )
    best = (nb, db, frac)
    if cfg.support == "highest":
        best = _highest_parallel(p, nb, db, best, cfg)
    n, d, f = best
    return Plane((float(n[0]), float(n[1]), float(n[2])), float(d), f)


def _inlier_fraction(
    p: NDArray[np.float64], n: NDArray[np.float64], d: float, cfg: TabletopConfig
) -> float:
    return float((np.abs(p @ n + d) < cfg.plane_threshold).mean())


def _over_support(
    labels: NDArray[np.int32],
    core: NDArray[np.bool_],
    h: NDArray[np.float64],
    cloud: NDArray[np.float32],
    plane: Plane,
    cfg: TabletopConfig,
    n: int,
) -> NDArray[np.bool_]:
    """(n + 1,) bool: components whose base (points within ``max_base_height``) stands over
    the support surface, i.e. mostly over grid cells (``support_cell`` [m], dilated by one)
    where the plane itself is seen. Drops robot arms and other things reaching down beside
    the table."""
    from scipy import ndimage

    axes = plane.axes()[:, :2] / cfg.support_cell
    flat = cloud.reshape(-1, 3)
    on_plane = np.flatnonzero(np.abs(h).ravel() < cfg.plane_threshold)  # no NaN: h is finite
    if len(on_plane) == 0:
        return np.zeros(n + 1, bool)
    ij = np.floor(flat[on_plane] @ axes).astype(np.int64)
    lo = ij.min(axis=0) - 2
    hi = ij.max(axis=0) + 3
    ij -= lo
    grid = np.zeros(hi - lo, bool)
    grid[ij[:, 0], ij[:, 1]] = True
    if cfg.min_region_fraction > 0:
        grid = _wide_areas(grid, cloud, h, plane, axes, lo, cfg)
    grid = ndimage.binary_dilation(grid, np.ones((3, 3), bool))
    base = np.flatnonzero((core & (h <= cfg.max_base_height)).ravel())
    lab = labels.ravel()[base]
    cells = np.floor(np.nan_to_num(flat[base], nan=0.0) @ axes).astype(np.int64) - lo
    inside = np.all((cells >= 0) & (cells < grid.shape), axis=1)
    ok = np.zeros(len(cells), bool)
    ok[inside] = grid[cells[inside, 0], cells[inside, 1]]
    tot = np.bincount(lab, minlength=n + 1)
    return np.bincount(lab, weights=ok, minlength=n + 1) / np.maximum(tot, 1) >= 0.5


def _wide_areas(
    grid: NDArray[np.bool_],
    cloud: NDArray[np.float32],
    h: NDArray[np.float64],
    plane: Plane,
    axes: NDArray[np.float64],
    lo: NDArray[np.int64],
    cfg: TabletopConfig,
) -> NDArray[np.bool_]:
    """The cells of the support's top-view ``grid`` (cell ``(floor(p @ axes) - lo)`` of a point
    p) in its wide areas: its connected regions, joined across gaps of up to 2 cells that no ray
    is seen through (a board seen at a grazing angle is sampled in stripes) but not across the
    floor seen past the table's edge, that hold ``min_region_fraction`` of the largest one's
    cells. What crosses the support's height beside it (a robot's link) is no part of it.
    ``cloud`` (H', W', 3) [m]: the image grid's points, ``h`` (H', W') [m] their heights
    (finite)."""
    from scipy import ndimage

    square = np.ones((3, 3), bool)
    regions, k = ndimage.label(grid, square)
    if k <= 1:
        return grid
    dilated = ndimage.binary_dilation(grid, square)
    if ndimage.label(dilated, square)[1] < k:  # some gaps close: only those no ray sees through
        # the ray to a point p below the plane crosses it at t p, t = -offset / (n . p) in
        # (0, 1) (the camera is above it); the gaps between the plane's areas are seen inside
        # the image box of its points (a homography keeps their convex hull)
        rows = np.flatnonzero((np.abs(h) < cfg.plane_threshold).any(axis=1))
        cols = np.flatnonzero((np.abs(h) < cfg.plane_threshold).any(axis=0))
        box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        p = cloud[box][(h[box] < -cfg.max_base_height) & np.isfinite(cloud[box][..., 2])]
        q = p @ np.column_stack([axes, plane.n]).astype(np.float32)
        f = q[:, :2] * (np.float32(-plane.offset) / q[:, 2])[:, None] - lo.astype(np.float32)
        inside = np.all((f >= 0) & (f < grid.shape), axis=1)
        ij = f[inside].astype(np.int64)  # truncation is the floor of the non-negative
        through = np.zeros(grid.shape, bool)
        through[ij[:, 0], ij[:, 1]] = True
        regions, _ = ndimage.label(grid | (dilated & ~through), square)
    sizes = np.bincount(regions[grid], minlength=int(regions.max()) + 1)
    sizes[0] = 0
    return grid & (sizes >= cfg.min_region_fraction * sizes.max())[regions]


def _attach_floating(
    labels: NDArray[np.int32],
    grounded: NDArray[np.bool_],
    cloud: NDArray[np.float32],
    plane: Plane,
    max_dist: float,
    joined: NDArray[np.int32] | None = None,
) -> NDArray[np.int32]:
    """Merge components that do not touch the plane (a mug's inside, a handle cut off by a depth
    jump) into the grounded component they border on the grid, when their plane-projected
    centroids are within ``max_dist`` [m], or within twice that when the cells over the plane
    (``joined``: their connected components, depth steps and one cell's gaps included) join
    the two: a drill
    standing on its battery, its grip and body cut off above it by the steps, reaches farther
    sideways. Nothing floats: what does not stand on the table is held by a neighbour."""
    from scipy import ndimage

    n = len(grounded) - 1
    if grounded[1:].all():
        return labels
    lab_flat = labels.ravel()
    on = np.flatnonzero(lab_flat)  # the components' cells only: most of the grid is table
    lab_on = lab_flat[on]
    xyz = np.nan_to_num(cloud.reshape(-1, 3)[on], nan=0.0).astype(np.float64)
    cnt = np.maximum(np.bincount(lab_on, minlength=n + 1), 1)
    cent = np.stack([np.bincount(lab_on, xyz[:, i], n + 1) for i in range(3)], 1) / cnt[:, None]
    cent = plane.project(cent)  # projection is affine: the centroid's is the projected centroid
    # grounded labels spread 2 cells, only around the floating components
    rows, cols = np.nonzero(~grounded[labels] & (labels > 0))
    r0, r1 = max(int(rows.min()) - 2, 0), int(rows.max()) + 3
    c0, c1 = max(int(cols.min()) - 2, 0), int(cols.max()) + 3
    box = labels[r0:r1, c0:c1]
    near_box = ndimage.grey_dilation(np.where(grounded[box], box, 0), size=(5, 5))
    near = np.zeros_like(labels)
    near[r0:r1, c0:c1] = near_box
    out = labels.copy()
    for lab in np.flatnonzero(~grounded[1:]) + 1:
        sel = labels == lab
        cand = near[sel]
        cand = cand[cand > 0]
        if len(cand) == 0:
            continue
        target = int(np.bincount(cand).argmax())
        apart = float(np.linalg.norm(cent[lab] - cent[target]))
        if apart <= max_dist or (
            joined is not None
            and apart <= 2.0 * max_dist
            and np.intersect1d(joined[sel], joined[labels == target]).any()
        ):
            out[sel] = target
    return out


def _structure(
    labels: NDArray[np.int32],
    cloud: NDArray[np.float32],
    plane: Plane,
    cfg: TabletopConfig,
    n: int,
) -> NDArray[np.bool_]:
    """(n + 1,) bool: components longer than ``max_footprint`` [m] on the support, or thin
    bars (over 0.3 m long, under 4 cm wide) on it: a shelf's back or side panel, a wall behind
    a counter; part of the furniture, not an object. Lengths are the footprint's axes, sqrt(12)
    times their standard deviations (exact for a uniform bar), from per-component moments of
    the plane-projected points."""
    on = np.flatnonzero(labels.ravel())
    lab = labels.ravel()[on]
    xy = np.nan_to_num(cloud.reshape(-1, 3)[on], nan=0.0).astype(np.float64) @ plane.axes()[:, :2]
    cnt = np.maximum(np.bincount(lab, minlength=n + 1), 1)

    def mean(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.bincount(lab, v, minlength=n + 1) / cnt

    mx, my = mean(xy[:, 0]), mean(xy[:, 1])
    sxx = mean(xy[:, 0] ** 2) - mx**2
    syy = mean(xy[:, 1] ** 2) - my**2
    sxy = mean(xy[:, 0] * xy[:, 1]) - mx * my
    root = np.sqrt(0.25 * (sxx - syy) ** 2 + sxy**2)
    major = np.sqrt(12.0 * np.maximum(0.5 * (sxx + syy) + root, 0.0))
    minor = np.sqrt(12.0 * np.maximum(0.5 * (sxx + syy) - root, 0.0))
    # a panel seen from its face is a thin bar however short a piece of it is in view
    return (major > cfg.max_footprint) | ((major > 0.3) & (minor < 0.04))


def _lab(rgb: NDArray[np.uint8]) -> NDArray[np.float32]:
    """(..., 3) float32 CIE Lab (OpenCV's 8-bit scaling) of an RGB image (..., 3) uint8."""
    import cv2

    return cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2LAB).astype(np.float32)


def _support_colour(
    lab: NDArray[np.float32], support: NDArray[np.bool_]
) -> tuple[NDArray[np.float32], NDArray[np.float64]] | None:
    """(median, robust spread) (3,) of the support cells' Lab colours (grid ``lab``); None when
    too little of the support (under 50 cells) is seen to tell."""
    if support.sum() < 50:
        return None
    ref = lab[support]
    med = np.median(ref, axis=0)
    # the robust spread, floored by the 8-bit quantisation and mild lighting changes
    spread = np.maximum(1.4826 * np.median(np.abs(ref - med), axis=0), [4.0, 2.0, 2.0])
    return med, spread


def _apart(
    lab: NDArray[np.float32],
    colour: tuple[NDArray[np.float32], NDArray[np.float64]],
    cfg: TabletopConfig,
) -> NDArray[np.bool_]:
    """(...) bool: Lab colours (..., 3) more than ``colour_sigmas`` robust standard deviations
    from the support's ``colour`` (lightness at half weight: a shadow on the table is none)."""
    d = (lab - colour[0]) / colour[1]
    dist2 = 0.25 * d[..., 0] ** 2 + d[..., 1] ** 2 + d[..., 2] ** 2
    return dist2 > cfg.colour_sigmas**2  # type: ignore[no-any-return]


def _colour_apart(
    rgb: NDArray[np.uint8], support: NDArray[np.bool_], cfg: TabletopConfig
) -> NDArray[np.bool_]:
    """(H', W') bool: grid cells whose colour (grid ``rgb``) differs from the support's cells
    (:func:`_apart`); all True when too little of the support is seen to tell."""
    lab = _lab(rgb)
    colour = _support_colour(lab, support)
    return np.ones(support.shape, bool) if colour is None else _apart(lab, colour, cfg)


def _quantiles(
    labels: NDArray[np.int32], values: NDArray[np.floating], n: int, q: float
) -> NDArray[np.float64]:
    """(n + 1,) the ``q`` quantile (by rank, 0 <= q <= 1) of ``values`` (grid, finite) over the
    cells of each component of ``labels``; inf for a component without cells."""
    on = labels.ravel() > 0
    lab, v = labels.ravel()[on], values.ravel()[on]
    counts = np.bincount(lab, minlength=n + 1)
    if len(lab) == 0:
        return np.full(n + 1, np.inf)
    ordered = v[np.lexsort((v, lab))]  # each component's cells sorted by value, picked by rank
    start = np.cumsum(counts) - counts
    rank = start + (q * np.maximum(counts - 1, 0)).astype(np.int64)
    return np.where(counts > 0, ordered[np.minimum(rank, len(ordered) - 1)], np.inf)


def _table_like(
    labels: NDArray[np.int32],
    rgb: NDArray[np.uint8],
    h: NDArray[np.float64],
    cfg: TabletopConfig,
    n: int,
    band: tuple[NDArray[np.float64], NDArray[np.bool_], float] | None = None,
    apart: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    """(n + 1,) bool: components of which at most a fifth differs from the support's colour
    (grid ``rgb``) and that are lower than ``table_like_height`` (their 90th percentile of
    height): depth noise on the table far from the camera, not a flat object (which differs in
    colour, or stands higher). With ``band`` (``low_objects``: the grid's heights of averaged
    depth, finite on the components; the cells that rise over the noise; the noise), also
    those under ``low_object_height`` on averaged depth of which at most half rises, and with
    ``low_by_depth`` none of which over half rises. ``apart``: the colour test of the grid's
    cells, when already made. All False with ``colour = False``."""
    out = np.zeros(n + 1, bool)
    on = labels.ravel() > 0
    lab = labels.ravel()[on]
    if not cfg.colour or len(lab) == 0:
        return out
    counts = np.bincount(lab, minlength=n + 1)
    low = _quantiles(labels, h, n, 0.9) < cfg.table_like_height
    if band is not None:
        risen = np.bincount(lab, weights=band[1].ravel()[on], minlength=n + 1) > 0.5 * counts
        if cfg.low_by_depth:
            low &= ~risen
        low |= ~risen & (_quantiles(labels, band[0], n, 0.75) < cfg.low_object_height)
    low &= counts > 0
    if not low.any():  # the colour test only for low components: most frames have none
        return out
    if apart is None:
        apart = _colour_apart(rgb, np.abs(h) < cfg.plane_threshold, cfg)
    coloured = np.bincount(lab, weights=apart.ravel()[on], minlength=n + 1)
    out[:] = low & (coloured <= 0.2 * counts)
    return out


def _block_mean_depth(depth: NDArray[np.floating], s: int) -> NDArray[np.float32]:
    """(H', W') float32 [m]: the mean depth of each grid cell's ``s`` x ``s`` block of pixels
    (rows ``i s .. i s + s - 1``), NaN where any of them has none (at depth edges, out of
    range: what is averaged there is not one surface)."""
    import cv2

    H, W = depth.shape
    Hs, Ws = -(-H // s), -(-W // s)
    d = np.asarray(depth, np.float32)
    if (Hs * s, Ws * s) != (H, W):  # partial blocks at the bottom and right: NaN-padded
        d = np.pad(d, ((0, Hs * s - H), (0, Ws * s - W)), constant_values=np.nan)
    # an integer shrink with INTER_AREA is the block mean, and a NaN spreads to its block
    mean = cv2.resize(d, (Ws, Hs), interpolation=cv2.INTER_AREA)
    return np.asarray(mean, np.float32)


def _window_mean_depth(depth: NDArray[np.floating], k: int) -> NDArray[np.float32]:
    """(H, W) float32 [m]: the mean of the valid depth in the ``k`` x ``k`` window centred on
    each pixel, NaN where the window has none."""
    import cv2

    d = np.asarray(depth, np.float32)
    valid = np.isfinite(d)
    total = cv2.blur(np.where(valid, d, np.float32(0)), (k, k), borderType=cv2.BORDER_CONSTANT)
    count = cv2.blur(valid.astype(np.float32), (k, k), borderType=cv2.BORDER_CONSTANT)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.float32(np.nan))  # type: ignore[no-any-return]


def _pixel_heights(
    plane: Plane, K: CameraIntrinsics, z: NDArray[np.floating], u: NDArray[Any], v: NDArray[Any]
) -> NDArray[np.float64]:
    """Heights [m] over ``plane`` of the pixels at columns ``u`` (1, W') and rows ``v`` (H', 1)
    [px] with depth ``z`` (H', W') [m]; NaN where z is. ``plane.height(K.backproject(u, v,
    z))`` broadcast, without forming the points: the height is linear in depth along each
    pixel's ray, its slope the sum of a row's and a column's term (a third of the time)."""
    n = plane.n
    slope = (n[0] * (u - K.cx) / K.fx + n[2]) + n[1] * (v - K.cy) / K.fy
    return np.asarray(z, np.float64) * slope + plane.offset  # type: ignore[no-any-return]


def _height_noise(hs: NDArray[np.float64], z: NDArray[np.floating], cfg: TabletopConfig) -> float:
    """Robust standard deviation [m per m of depth] of the heights ``hs`` (grid [m]) of the
    support's cells (within ``plane_threshold`` of it) over their depth ``z`` (grid [m]): stereo
    depth noise grows as z^2 along the ray, so a plane's height noise grows as z. inf when
    fewer than 50 support cells are seen (no low objects are looked for then)."""
    with np.errstate(invalid="ignore"):
        on = (np.abs(hs) < cfg.plane_threshold) & (z > 0)
    if on.sum() < 50:
        return float("inf")
    r = hs[on][::2] / z[on][::2]  # every other cell: as robust, half the sorting
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def _low_cells(
    frame: RGBDFrame,
    plane: Plane,
    s: int,
    h: NDArray[np.float64],
    cfg: TabletopConfig,
    apart: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], float]:
    """(heights, rises, noise) on the grid of stride ``s``: the heights [m] of the cells'
    block-mean depth (their samples' ``h`` where a block lacks depth); the cells whose height
    clears the noise (``noise_sigmas`` times ``noise`` [m per m of depth] at their depth, half
    as many for the cells ``apart`` from the support in colour, and ``low_min_height``) below
    ``max_height`` and ``max_depth``; the noise. A cell's block holds its own sample pixel, so
    a cell that rises has depth of its own."""
    zs = _block_mean_depth(frame.depth, s)
    c = (s - 1) / 2.0  # the block's centre pixel
    u = np.arange(zs.shape[1])[None, :] * s + c
    v = np.arange(zs.shape[0])[:, None] * s + c
    hs = _pixel_heights(plane, frame.intrinsics, zs, u, v)
    noise = _height_noise(hs, zs, cfg)
    with np.errstate(invalid="ignore"):
        sigmas = cfg.noise_sigmas if apart is None else np.where(apart, 0.5, 1.0) * cfg.noise_sigmas
        floor = np.maximum(cfg.low_min_height, sigmas * noise * zs)
        rises = (hs > floor) & (hs < cfg.max_height) & (zs < cfg.max_depth)
    return np.where(np.isnan(hs), h, hs), rises, noise


def _grid_colour(
    rgb: NDArray[np.uint8], h: NDArray[np.float64], cfg: TabletopConfig
) -> tuple[tuple[NDArray[np.float32], NDArray[np.float64]] | None, NDArray[np.bool_]]:
    """(the support's colour or None, the cells apart from it) of the grid's ``rgb``, the
    support's cells those within ``plane_threshold`` of heights ``h``: the colour test's
    (:func:`_colour_apart`), made once for it and for the low components' masks."""
    lab = _lab(rgb)
    colour = _support_colour(lab, np.abs(h) < cfg.plane_threshold)
    return colour, np.ones(h.shape, bool) if colour is None else _apart(lab, colour, cfg)


def _low_mask_heights(
    frame: RGBDFrame,
    plane: Plane,
    s: int,
    box: tuple[int, int, int, int],
    colour: tuple[NDArray[np.float32], NDArray[np.float64]] | None,
    cfg: TabletopConfig,
) -> tuple[NDArray[np.float64], NDArray[np.bool_] | None]:
    """(heights [m] of depth averaged over a window of a grid cell's size, 2 (s // 2) + 1
    pixels, odd: as smooth as a cell's block; the pixels unlike the support's ``colour``, or
    None) of the image box ``(v0, v1, u0, u1)`` [px]."""
    v0, v1, u0, u1 = box
    r = s // 2
    a0, b0 = max(v0 - r, 0), max(u0 - r, 0)
    zm = _window_mean_depth(frame.depth[a0 : v1 + r, b0 : u1 + r], 2 * r + 1)
    zm = zm[v0 - a0 : v1 - a0, u0 - b0 : u1 - b0]
    u, v = np.arange(u0, u1)[None, :], np.arange(v0, v1)[:, None]
    hm = _pixel_heights(plane, frame.intrinsics, zm, u, v)
    unlike = None if colour is None else _apart(_lab(frame.rgb[v0:v1, u0:u1]), colour, cfg)
    return hm, unlike


def _low_levels(
    labels: NDArray[np.int32],
    heights: NDArray[np.float64],
    rises: NDArray[np.bool_],
    noise: float,
    z: NDArray[np.floating],
    cfg: TabletopConfig,
    n: int,
) -> NDArray[np.float64]:
    """(n + 1,) [m] the height at which each low component's full-resolution mask has its edge
    (module doc; ``heights``: the grid's, finite on the components), NaN for the others. A low
    component has most of its cells rise (``rises``, over the noise): where the noise is too
    high for that (``noise`` [m per m of depth], at depth ``z``), or the plane is off, the
    mask is made as for any other."""
    level = np.full(n + 1, np.nan)
    if not np.isfinite(noise):
        return level
    on = labels.ravel() > 0
    lab = labels.ravel()[on]
    risen = np.bincount(lab, weights=rises.ravel()[on], minlength=n + 1)
    top = _quantiles(labels, heights, n, 0.75)
    low = (top < cfg.low_object_height) & (risen > 0.5 * np.bincount(lab, minlength=n + 1))
    z_mid = _quantiles(labels, np.nan_to_num(z, nan=0.0), n, 0.5)[low]
    level[low] = np.maximum(cfg.edge_fraction * top[low], cfg.edge_sigmas * noise * z_mid)
    return level


def _depth_steps(
    z: NDArray[np.floating], rel_jump: float
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(far, near) (H, W) bool: grid cells on the far side of a depth discontinuity with any
    8-neighbour (a jump of more than ``rel_jump`` times the larger depth), and on the near side
    of one with a 4-neighbour.

    Components break at both (a robot's thin gripper reaching down to the table is not joined
    to its arm, whose base would then seem to stand on the table); the near cells still count
    for the size of the component they border (dropping them ate a cell all round every object,
    which left a 3 cm box at 1.7 m too few cells to count). NaN neighbours compare False:
    missing depth is not a discontinuity.
    """
    far = np.zeros(z.shape, bool)
    near = np.zeros(z.shape, bool)
    H, W = z.shape
    # (rows, cols) of a cell and of its neighbour: down, right, down-right, down-left
    pairs = (
        ((slice(0, H - 1), slice(None)), (slice(1, H), slice(None))),
        ((slice(None), slice(0, W - 1)), (slice(None), slice(1, W))),
        ((slice(0, H - 1), slice(0, W - 1)), (slice(1, H), slice(1, W))),
        ((slice(0, H - 1), slice(1, W)), (slice(1, H), slice(0, W - 1))),
    )
    with np.errstate(invalid="ignore"):
        for k, (a, b) in enumerate(pairs):
            za, zb = z[a], z[b]
            step = np.abs(za - zb) > rel_jump * np.fmax(za, zb)
            far[a] |= step & (za > zb)
            far[b] |= step & (zb > za)
            if k < 2:  # near sides of steps to 4-neighbours only: the seed of the mask
                near[a] |= step & (za < zb)
                near[b] |= step & (zb < za)
    return far, near


class TabletopSegmenter:
    """Unsupervised segmentation of objects standing on a support plane (see module doc).

    ``up``: (3,) unit vector, up (minus gravity) in the camera frame, when it is known (the
    cell's calibration, the camera's IMU, ``--up``); the support is then the highest
    horizontal surface (see :func:`fit_support_plane`).
    """

    def __init__(
        self, config: TabletopConfig | None = None, up: NDArray[np.floating] | None = None
    ) -> None:
        self.config = config or TabletopConfig()
        self.up = None if up is None else np.asarray(up, dtype=np.float64).reshape(3)
        _up_cone(self.up, self.config)  # a bad up fails here, not on the first frame

    def support_plane(self, frame: RGBDFrame) -> Plane:
        """The support plane of ``frame``; PerceptionError saying what the depth holds when
        it cannot give one (empty, in millimetres, wrongly scaled, interlaced)."""
        frame.require_depth()
        cfg = self.config
        s = _grid_stride(cfg, frame.intrinsics.width)
        cloud = frame.organized_cloud(s)
        z = cloud[..., 2]
        usable = np.isfinite(z) & (z < cfg.max_depth)
        if usable.sum() < 50 or np.median(z[usable]) < MIN_PLAUSIBLE_DEPTH:
            seen = describe_depth(frame.depth, max_depth=cfg.max_depth, stride=s)
            raise PerceptionError(
                f"cannot fit a support plane in frame '{frame.frame}': "
                f"{seen or f'only {int(usable.sum())} grid points have depth'}"
            )
        return fit_support_plane(cloud, cfg, self.up)

    def segment(self, frame: RGBDFrame, limit: int | None = None) -> list[Segment]:
        """Segments sorted by area (largest first); empty when nothing stands on the plane.

        ``limit``: full-resolution masks for only the ``limit`` largest components (by their
        area on the grid): the online case of one target skips the others' refinement.
        """
        if limit is not None and limit < 1:
            raise PerceptionError(f"limit must be None or >= 1, got {limit}")
        import cv2
        from scipy import ndimage

        cfg = self.config
        plane = self.support_plane(frame)
        s = _grid_stride(cfg, frame.intrinsics.width)
        cloud = frame.organized_cloud(s)
        z = cloud[..., 2]
        h = np.nan_to_num(plane.height(cloud), nan=-1.0)
        above = (
            (h > cfg.min_height)
            & (h < cfg.max_height)
            & (np.nan_to_num(z, nan=1e9) < cfg.max_depth)
        )
        # and what rises above the depth noise, however low (the support's colour and the
        # cells unlike it; band: heights of averaged depth, the cells that rise, the noise)
        colour, apart = None, None
        if cfg.low_objects and cfg.colour:
            colour, apart = _grid_colour(frame.rgb[::s, ::s], h, cfg)
        band = _low_cells(frame, plane, s, h, cfg, apart) if cfg.low_objects else None
        in_band = above.copy()  # what stands in the height band (tall objects' cells)
        if band is not None:
            if np.isfinite(band[2]):  # a sample over min_height on a block under 2 noise
                with np.errstate(invalid="ignore"):  # sigmas is one pixel's noise
                    above &= band[0] > 2.0 * band[2] * np.nan_to_num(z, nan=0.0)
            above |= band[1]
        far, near = _depth_steps(z, cfg.depth_jump)
        if band is not None:  # a low near side risen over the noise hides a mere sliver of the
            near &= ~band[1] | (band[0] >= cfg.low_object_height)  # table: a 2 cm handle's edge
        # components break at both sides of every step (a thin gripper reaching down is not
        # joined to its arm), but the near side's cells count for the size of the component
        # they border: a 3 cm box far away is mostly edge
        core = above & ~far & ~near
        labels, n = ndimage.label(core, structure=np.ones((3, 3), bool))
        if n == 0:
            return []
        min_cells = max(1, cfg.min_area // (s * s))
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        low = np.bincount(labels[core & (h <= cfg.max_base_height)], minlength=n + 1)
        grounded = low >= cfg.min_base_fraction * np.maximum(sizes, 1)
        grounded[0] = False
        grounded &= _over_support(labels, core, h, cloud, plane, cfg, n)
        square = np.ones((3, 3), bool)  # a cell's gap (no depth at the step's edge) joins
        joined = ndimage.label(ndimage.binary_dilation(above, square), structure=square)[0]
        labels = _attach_floating(labels, grounded, cloud, plane, cfg.attach_distance, joined)
        edge = np.where(above & near & ~far, ndimage.grey_dilation(labels, size=(3, 3)), 0)
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        sizes += np.bincount(edge.ravel(), minlength=n + 1)
        sizes[0] = 0
        keep = np.flatnonzero(
            (sizes >= min_cells)
            & grounded
            & ~_structure(labels, cloud, plane, cfg, n)
            & ~_table_like(labels, frame.rgb[::s, ::s], h, cfg, n, band, apart)
        )
        if len(keep) == 0:
            return []
        level = np.full(n + 1, np.nan)  # where a low component's mask has its edge
        if band is not None:  # of the kept components
            kept = np.where(np.isin(labels, keep), labels, 0)
            level = _low_levels(kept, *band, z, cfg, n)
            # a tall object keeps to the height band: the cells under its floor that rise over
            # the noise are its foot, where stereo smears the table into it
            labels[~in_band & ~np.isfinite(level)[labels]] = 0
        if limit is not None:  # largest first, stop once ``limit`` masks are made
            keep = keep[np.argsort(-sizes[keep], kind="stable")]
        # full resolution, inside each component's box: upsample the grid label, grow into
        # above-plane or depthless pixels nearby, close, fill holes
        H, W = frame.shape
        k = max(3, 2 * cfg.close_px + 1)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        grow = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * s + 1, 2 * s + 1))
        K = frame.intrinsics
        boxes = ndimage.find_objects(labels)
        pad = 2 * s + k
        segments: list[Segment] = []
        for lab in keep:
            if limit is not None and len(segments) >= limit:
                break
            sl = boxes[lab - 1]
            v0, v1 = max(sl[0].start * s - pad, 0), min(sl[0].stop * s + pad, H)
            u0, u1 = max(sl[1].start * s - pad, 0), min(sl[1].stop * s + pad, W)
            # the full-resolution mask grows from the component's cells off its depth steps
            # (an edge cell's block reaches past the edge onto what is seen behind); the growth
            # below brings the silhouette back
            g = labels[v0 // s : -(-v1 // s), u0 // s : -(-u1 // s)] == lab
            m0 = np.repeat(np.repeat(g, s, axis=0), s, axis=1)
            m0 = m0[v0 - (v0 // s) * s :, u0 - (u0 // s) * s :][: v1 - v0, : u1 - u0]
            z_c = frame.depth[v0:v1, u0:u1]
            vv, uu = np.mgrid[v0:v1, u0:u1]
            hf = plane.height(K.backproject(uu, vv, z_c))
            low_at, score_at, unlike = cfg.min_height * 0.5, cfg.min_height, None
            if np.isfinite(level[lab]):  # a low one: heights of averaged depth, to its level
                hf, unlike = _low_mask_heights(frame, plane, s, (v0, v1, u0, u1), colour, cfg)
                low_at = score_at = float(level[lab])
            rise = hf > low_at  # what differs in colour from the table: half as high
            if unlike is not None:
                rise |= unlike & (hf > 0.5 * low_at)
            candidate = ~np.isfinite(hf) | (rise & (hf < cfg.max_height))
            grown = cv2.dilate(m0.astype(np.uint8), grow).astype(bool) & candidate
            crop = cv2.morphologyEx(grown.astype(np.uint8), cv2.MORPH_CLOSE, kernel).astype(bool)
            crop = ndimage.binary_fill_holes(crop)
            pieces, npieces = ndimage.label(crop)  # keep the piece holding the seed
            if npieces > 1:
                counts = np.bincount(pieces[m0], minlength=npieces + 1)
                counts[0] = 0
                crop = pieces == int(np.argmax(counts))
            valid = np.isfinite(z_c) & crop
            if valid.sum() < cfg.min_area * 0.25:
                continue
            score = float(np.clip((hf[valid] > score_at).mean(), 0.0, 1.0))
            mask = np.zeros((H, W), bool)
            mask[v0:v1, u0:u1] = crop
            segments.append(Segment(mask, score, "object", plane=plane))
        segments.sort(key=lambda sg: -sg.area)
        return segments
