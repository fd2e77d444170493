"""Identification: which library object (or ``unknown``) a segment's cloud shows.

Two cues, cheap first: the size of the view against each model's resting poses (height above
the support plane and footprint: a partial view is never much larger than the object, and
its height above the table is the object's), then registration of the candidates that pass
the size gate, best size cues first. A candidate counts only when its pose is accepted
(fitness, RMSE and the free-space check of :func:`~mobigrasp.perception.pose.estimate_pose`);
when none is, the segment is ``unknown``. The accepted ones compete on a cost, lowest wins;
``IdentifyConfig.scoring`` picks it:

- ``scene`` (default): the pose is first settled on the support plane (lowered or raised
  onto it, then the best of a small grid of slides along it and turns about its normal, from
  the estimate and from the estimate levelled into its nearest resting pose): the
  registration alone let a too-large look-alike sink a few millimetres into the table so
  that its top met the view's, and a tilt of a degree or two left a right model's end
  floating. The cost is then how well the model *and the table* explain
  the measured depths along the camera rays (the stereo noise model of
  :func:`~mobigrasp.perception.pose_refine.ray_cost`; a ray that misses the model ends on
  the plane, so the table's own pixels that the segment kept cost no model anything) plus
  the share of the posed model's pixels behind which the camera sees farther (pixel by
  pixel, no sideways margin: a model a few millimetres too wide shows). The size cue
  estimates the view's height without bias (the noise along the plane's normal, not along
  the ray) and also doubts a view much smaller than the footprint, so that the right model
  ranks among the registered ones in a library of 32 look-alikes. A doubtful best answer
  (cost above ``extend_above``), or none, has the next ``extra_candidates`` registered too.
- ``rays``: the previous release's, kept for comparison (bench/identification_scale.py):
  the depths along the rays against the model alone, plus the free-space violation, times
  ``1 + (1 - size cue)^2``; the looser size cue (its height 2 sigma of ray noise low).

Measured on rendered multi-object scenes (docs/results/identification_scale.md): with 32
library objects, look-alikes among them, ``rays`` named 74.9 % of the known objects right and
``scene`` 97.7 % (three of its four misses between near twins, extents within 3 mm); with 8
objects, 97.7 % and 100 %.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds, choices
from mobigrasp.errors import PerceptionError
from mobigrasp.geometry.rotations import matrix_from_axis_angle
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.pose import (
    PoseConfig,
    PoseEstimate,
    estimate_pose,
)
from mobigrasp.perception.pose_refine import _cast, _raycaster, _tukey, _view_rays, ray_cost
from mobigrasp.perception.pose_scoring import _model_data, noise_sigma
from mobigrasp.perception.segmentation import Plane

__all__ = ["Identification", "IdentifyConfig", "identify", "size_score"]

UNKNOWN = "unknown"
#: view points of the shape cue
_CUE_POINTS = 1000
#: calibrated size cue: height slack [m] + share of the model's height, plus 2 sigma of the
#: noise along the normal; twice as wide below the model's height (a neighbour may hide the top)
_HEIGHT_SLACK, _HEIGHT_SHARE, _BELOW = 0.004, 0.05, 2.0
#: calibrated size cue: a view whose footprint extent is under (1 - this share) of the model's
#: is doubted, softly, with this share as the scale (occlusion can explain it)
_SHORT_SHARE = 0.3
#: calibrated size cue: at least this share of the loose one (what a contaminated or split
#: segment of the object still earns)
_LOOSE_SHARE = 0.3


@dataclass(frozen=True)
class IdentifyConfig:
    """``size_tolerance``: relative slack of the size cue; ``min_size_score``: gate before
    registration; ``max_candidates``: at most this many models registered per segment, best
    size cues first (the size cue alone cannot rank a small view among larger models: a
    partial view may be smaller than its object).

    ``scoring``: ``scene`` (settled on the plane, depths against model and table, hidden
    pixels) or ``rays`` (the previous release's); see the module docstring. For ``scene``:
    when no candidate is accepted or the best costs more than ``extend_above`` (a right
    answer costs under 0.31 in 95 % of rendered views), the next ``extra_candidates`` by size
    cue are registered too;
    ``settle_shift`` [m] the slide along the plane (-, 0, + on each axis), ``settle_turn``
    [deg] the turn about its normal (-, 0, +), ``level_within`` [deg] how near a resting
    pose the estimate must be to be tried levelled into it as well (0: never),
    ``hidden_weight`` the weight of the share of hidden pixels, ``hidden_margin`` [m] how much
    farther than the model (plus 3 sigma of stereo noise) the camera must see for a pixel to
    count as hidden.

    ``merge_pieces``: join touching segments that one model explains together
    (:mod:`mobigrasp.perception.merge`): masks within ``merge_gap_px`` [px] and clouds within
    ``merge_gap`` [m] of each other."""

    size_tolerance: float = field(default=0.2, metadata=bounds(0.01, 5.0))
    min_size_score: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    max_candidates: int = field(default=8, metadata=bounds(1, 1000))
    scoring: Literal["scene", "rays"] = field(default="scene", metadata=choices("scene", "rays"))
    extend_above: float = field(default=0.4, metadata=bounds(0.0, 10.0))
    extra_candidates: int = field(default=8, metadata=bounds(0, 1000))
    settle_shift: float = field(default=0.003, metadata=bounds(0.0, 0.05))
    settle_turn: float = field(default=4.0, metadata=bounds(0.0, 45.0))
    level_within: float = field(default=10.0, metadata=bounds(0.0, 90.0))
    hidden_weight: float = field(default=1.0, metadata=bounds(0.0, 100.0))
    hidden_margin: float = field(default=0.005, metadata=bounds(0.0, 0.1))
    merge_pieces: bool = True
    merge_gap_px: int = field(default=3, metadata=bounds(0, 100))
    merge_gap: float = field(default=0.01, metadata=bounds(0.0, 0.2))


@dataclass(frozen=True)
class Identification:
    """The identity of one segment: ``label`` (a model name or ``unknown``), ``score`` in
    [0, 1], the accepted ``estimate`` of that model (None when unknown; the registration's
    pose, not the settled one the ``scene`` cost used), and the per-model ``scores`` (size
    cue x fitness; 0 for models gated out or rejected) with reasons."""

    label: str
    score: float
    estimate: PoseEstimate | None
    scores: dict[str, float]
    reasons: dict[str, str]


def _extent2(p: NDArray[np.float64], robust: bool = False) -> NDArray[np.float64]:
    """Sorted (2,) extents of 2-D points along their principal axes (2-98 percentiles; with
    ``robust`` the 10-90 percentiles scaled by 1/0.8, which some per cent of points from a
    touching neighbour do not stretch)."""
    c = p - np.median(p, axis=0)
    _, _, vt = np.linalg.svd(c - c.mean(axis=0), full_matrices=False)
    e = c @ vt.T
    if robust:
        return np.sort((np.percentile(e, 90, axis=0) - np.percentile(e, 10, axis=0)) / 0.8)[::-1]
    return np.sort(np.percentile(e, 98, axis=0) - np.percentile(e, 2, axis=0))[::-1]


def size_score(
    model: ObjectModel,
    points_camera: ArrayLike,
    plane: Plane | None,
    tolerance: float = 0.2,
    rest_poses: NDArray[np.float64] | None = None,
    noise_coeff: float = 0.0,
    *,
    calibrated: bool = True,
) -> float:
    """How well the view's size fits the model, in [0, 1] (1: a perfect fit).

    With a plane: the view's height above it must match the model's height in one of its
    resting poses and its footprint must not exceed the model's. Without: the view's principal
    extents must not exceed the model's. ``noise_coeff`` (sigma_z = c z^2) widens the gates by
    the depth noise and removes its bias from the observed height (the top percentile of noisy
    heights overshoots the top).

    ``calibrated`` (the default): the overshoot is 1 sigma of the noise along the plane's
    normal (the rays meet the table obliquely, so only part of the ray noise lies along the
    normal: 2 sigma of ray noise put views 11 mm low, median, on rendered scenes), the height
    gate is 4 mm + 5 % + 2 sigma of that noise (twice that below the model's height, which a
    neighbour may hide), and a view whose footprint is under 70 % of the model's is doubted softly;
    the cue is at least 0.3 x the loose one (a neighbour's points in the segment lift the
    top; a split segment is smaller). False: the previous release's loose cue (the top 2
    sigma of ray noise low, a 20 % + 2 sigma height gate).
    """
    p = np.asarray(points_camera, dtype=float)
    if len(p) < 10:
        return 0.0
    tol = float(tolerance)
    sigma = float(noise_coeff * np.median(p[:, 2]) ** 2)
    if plane is None:
        c = p - p.mean(axis=0)
        _, _, vt = np.linalg.svd(c, full_matrices=False)
        obs = np.sort(np.percentile(c @ vt.T, 98, axis=0) - np.percentile(c @ vt.T, 2, axis=0))
        ext = np.sort(model.extents)
        over = np.maximum(obs / (ext * (1 + tol)) - 1.0, 0.0)
        return float(np.exp(-np.sum((over / tol) ** 2)) * min(1.0, obs[-1] / (0.5 * ext[-1])))
    heights = plane.height(p)
    top = float(np.percentile(heights, 98))
    h_loose = max(top - 2.0 * sigma, 0.0)
    # the noise along the normal: sigma_z times the ray's cosine to it
    cos_n = np.abs(p @ plane.n) / np.maximum(np.linalg.norm(p, axis=1), 1e-9)
    sigma_n = float(np.median(noise_coeff * p[:, 2] ** 2 * cos_n))
    h_obs = max(top - sigma_n, 0.0)
    flat = plane.project(p)
    # 2-D footprint in the plane: drop the normal component through an orthonormal basis
    foot_obs = _extent2(flat @ plane.axes()[:, :2], robust=True)
    rests = rest_poses if rest_poses is not None else _model_data(model).stable_poses(PoseConfig())
    best = 0.0
    mp = np.asarray(model.points)
    for T in rests:
        q = mp @ T[:3, :3].T + T[:3, 3]
        h = float(q[:, 2].max() - q[:, 2].min())
        foot = _extent2(q[:, :2])
        over = np.maximum(foot_obs / (foot * (1 + tol) + 2.0 * sigma) - 1.0, 0.0)
        s_f = float(np.exp(-np.sum((over / tol) ** 2)))
        loose = s_f * float(np.exp(-(((h_loose - h) / (tol * h + 2.0 * sigma)) ** 2)))
        if not calibrated:
            best = max(best, loose)
            continue
        w = _HEIGHT_SLACK + _HEIGHT_SHARE * h + 2.0 * sigma_n
        s_h = np.exp(-(((h_obs - h) / (w * (_BELOW if h_obs < h else 1.0))) ** 2))
        short = np.maximum(1.0 - (foot_obs + 2.0 * sigma) / (foot * (1 - _SHORT_SHARE)), 0.0)
        s_u = np.exp(-np.sum((short / _SHORT_SHARE) ** 2))
        # a neighbour's points in the segment lift the top, a split segment shrinks the
        # footprint: the loose cue, scaled down, keeps such a view's object in the running
        best = max(best, float(s_h * s_f * s_u), _LOOSE_SHARE * loose)
    return best


# --- the scene cost ----------------------------------------------------------------------------
def _scene_costs(
    model: ObjectModel,
    view: NDArray[np.float64],
    T: NDArray[np.float64],
    sigma: NDArray[np.float64],
    plane: Plane,
    kernel_sigmas: float,
) -> NDArray[np.float64]:
    """(K,) mean Tukey loss of the view's depths (N, 3) [m] against the posed model in front
    of the plane, for poses T (K, 4, 4): each ray ends on the model or, missing it, on the
    plane (:func:`~mobigrasp.perception.pose_refine.ray_costs` with the table added)."""
    ray_len, dirs, k = _view_rays(view, sigma, kernel_sigmas, 0.004)
    t_hit, _ = _cast(_raycaster(model), dirs, T)
    nd = dirs @ plane.n
    with np.errstate(divide="ignore", invalid="ignore"):
        t_plane = np.where(nd < -1e-9, -plane.offset / nd, np.inf)
    return _tukey(np.minimum(t_hit, t_plane[None]) - ray_len, k)


def _settle_grid(
    model: ObjectModel, T: NDArray[np.float64], plane: Plane, cfg: IdentifyConfig
) -> NDArray[np.float64]:
    """(27, 4, 4) T_camera_object: the pose T (4, 4) moved along the plane's normal until the
    model touches the plane, then slid along it (-, 0, + ``settle_shift`` on each axis) and
    turned about its normal through the model's centroid (-, 0, + ``settle_turn``)."""
    v = np.asarray(model.vertices) @ T[:3, :3].T + T[:3, 3]
    lift = -float(plane.height(v).min()) * plane.n
    centre = v.mean(axis=0) + lift
    ax = plane.axes()
    steps = (-cfg.settle_shift, 0.0, cfg.settle_shift)
    out = []
    for turn in (-cfg.settle_turn, 0.0, cfg.settle_turn):
        R = matrix_from_axis_angle(plane.n * np.radians(turn))
        for a in steps:
            for b in steps:
                Tk = np.eye(4)
                Tk[:3, :3] = R @ T[:3, :3]
                Tk[:3, 3] = R @ (T[:3, 3] + lift - centre) + centre + a * ax[:, 0] + b * ax[:, 1]
                out.append(Tk)
    return np.stack(out)


def _levelled(
    model: ObjectModel,
    T: NDArray[np.float64],
    plane: Plane,
    rests: NDArray[np.float64],
    within: float,
) -> NDArray[np.float64] | None:
    """The pose T (4, 4) turned into the nearest of the resting poses ``rests`` (K, 4, 4)
    T_rest_object on the plane, its heading and centroid kept; None when that is more than
    ``within`` [deg] away (the object may lean on another)."""
    axes = plane.axes()
    R_plane_object = axes.T @ T[:3, :3]
    best: tuple[float, NDArray[np.float64]] | None = None
    for rest in rests:
        M = R_plane_object @ rest[:3, :3].T  # a turn about the normal, when T rests so
        yaw = np.arctan2(M[1, 0] - M[0, 1], M[0, 0] + M[1, 1])
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ rest[:3, :3]
        angle = np.degrees(np.arccos(np.clip((np.trace(R.T @ R_plane_object) - 1) / 2, -1, 1)))
        if best is None or angle < best[0]:
            best = (float(angle), axes @ R)
    if best is None or best[0] > within:
        return None
    centroid = np.asarray(model.vertices).mean(axis=0)
    out = np.eye(4)
    out[:3, :3] = best[1]
    out[:3, 3] = T[:3, :3] @ centroid + T[:3, 3] - best[1] @ centroid
    return out


def _hidden_share(
    model: ObjectModel,
    T: NDArray[np.float64],
    frame: RGBDFrame,
    view: NDArray[np.float64],
    noise_coeff: float,
    margin: float,
) -> float:
    """Share of the posed model's pixels (T (4, 4) T_camera_object) with depth behind which
    the frame sees farther, by more than ``margin`` [m] plus 3 sigma of stereo noise: every
    pixel of the model's silhouette, ray cast, over the box of it and the view (N, 3)."""
    K = frame.intrinsics
    lo, hi = model.bounds
    corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(3, -1).T  # (8, 3)
    c = np.vstack([corners @ T[:3, :3].T + T[:3, 3], view])
    if np.any(c[:, 2] <= 1e-3):
        return 0.0
    u = K.fx * c[:, 0] / c[:, 2] + K.cx
    v = K.fy * c[:, 1] / c[:, 2] + K.cy
    u0, u1 = max(int(u.min()) - 1, 0), min(int(u.max()) + 2, K.width)
    v0, v1 = max(int(v.min()) - 1, 0), min(int(v.max()) + 2, K.height)
    if u1 <= u0 or v1 <= v0:
        return 0.0
    uu, vv = np.meshgrid(np.arange(u0, u1, dtype=float), np.arange(v0, v1, dtype=float))
    d = np.stack([(uu - K.cx) / K.fx, (vv - K.cy) / K.fy, np.ones_like(uu)], -1).reshape(-1, 3)
    norm = np.linalg.norm(d, axis=1)
    t_hit, _ = _cast(_raycaster(model), d / norm[:, None], T[None])
    z_model = t_hit[0] / norm  # depth along the optical axis, inf off the model
    z_seen = frame.depth[v0:v1, u0:u1].astype(float).ravel()
    on = np.isfinite(z_model) & np.isfinite(z_seen)
    if not on.any():
        return 0.0
    zm = z_model[on]
    return float(np.mean(z_seen[on] > zm + margin + 3.0 * noise_sigma(zm, noise_coeff)))


def _scene_cost(
    model: ObjectModel,
    T: NDArray[np.float64],
    view: NDArray[np.float64],
    sigma: NDArray[np.float64],
    plane: Plane | None,
    frame: RGBDFrame | None,
    pcfg: PoseConfig,
    cfg: IdentifyConfig,
) -> tuple[float, str]:
    """The ``scene`` cost of an accepted pose T (4, 4) and its account for the reasons."""
    if plane is None:
        rays = ray_cost(model, view, T, sigma, kernel_sigmas=pcfg.ray_kernel_sigmas)
    else:  # the estimate and, levelled into its resting pose, its twin, both settled
        starts = [T]
        if cfg.level_within > 0:
            rests = _model_data(model).stable_poses(pcfg)
            level = _levelled(model, T, plane, rests, cfg.level_within)
            starts += [] if level is None else [level]
        grid = np.concatenate([_settle_grid(model, S, plane, cfg) for S in starts])
        costs = _scene_costs(model, view, grid, sigma, plane, pcfg.ray_kernel_sigmas)
        T = grid[int(np.argmin(costs))]
        rays = float(costs.min())
    hidden = 0.0
    if frame is not None and cfg.hidden_weight > 0:
        hidden = _hidden_share(model, T, frame, view, pcfg.depth_noise_coeff, cfg.hidden_margin)
    cost = rays + cfg.hidden_weight * hidden
    return cost, f"scene cost {cost:.3f} (rays {rays:.3f}, hidden {hidden:.3f})"


def _rays_cost(
    model: ObjectModel,
    T: NDArray[np.float64],
    free_space: float,
    view: NDArray[np.float64],
    sigma: NDArray[np.float64],
    size: float,
    pcfg: PoseConfig,
) -> tuple[float, str]:
    """The previous release's cost (``rays``) of an accepted pose T (4, 4) whose free-space
    violation the estimate measured, and its account."""
    cost = ray_cost(model, view, T, sigma, kernel_sigmas=pcfg.ray_kernel_sigmas)
    cost += pcfg.ray_violation_weight * free_space
    # a poor size fit counts against the candidate, quadratically: a cue of 0.9 adds 1 %,
    # one of 0.5 adds 25 % (linearly, the right object's near-miss cue lost it to
    # look-alikes with a perfect cue: docs/perception.md)
    cost *= 1.0 + (1.0 - size) ** 2
    return cost, f"ray cost {cost:.3f}"


def identify(
    points_camera: ArrayLike,
    models: Sequence[ObjectModel],
    *,
    plane: Plane | None = None,
    pose_config: PoseConfig | None = None,
    config: IdentifyConfig | None = None,
    frame: RGBDFrame | None = None,
) -> Identification:
    """Identify the object whose view (N, 3) [m] (camera frame, outliers removed) is given."""
    if not models:
        raise PerceptionError(
            "identification needs at least one candidate model (the library is empty)"
        )
    cfg = config or IdentifyConfig()
    pcfg = pose_config or PoseConfig()
    p = np.asarray(points_camera, dtype=float)
    sizes = {
        m.name: size_score(
            m,
            p,
            plane,
            cfg.size_tolerance,
            _model_data(m).stable_poses(pcfg) if plane is not None else None,
            pcfg.depth_noise_coeff,
            calibrated=cfg.scoring == "scene",
        )
        for m in models
    }
    ranked = sorted(models, key=lambda m: -sizes[m.name])
    scores = {m.name: 0.0 for m in models}
    reasons = {
        m.name: f"size cue {sizes[m.name]:.2f} below {cfg.min_size_score}"
        if sizes[m.name] < cfg.min_size_score
        else f"size cue {sizes[m.name]:.2f} ranks below the {cfg.max_candidates} best"
        for m in models
    }
    rng = np.random.default_rng(pcfg.seed)
    view = p if len(p) <= _CUE_POINTS else p[rng.choice(len(p), _CUE_POINTS, replace=False)]
    sigma = noise_sigma(view[:, 2], pcfg.depth_noise_coeff)

    def compete(candidates: Sequence[ObjectModel]) -> tuple[float, PoseEstimate] | None:
        """Register the candidates; the accepted one of lowest cost (scores, reasons kept)."""
        best: tuple[float, PoseEstimate] | None = None
        for m in candidates:
            est = estimate_pose(m, p, plane=plane, config=pcfg, frame=frame)
            reasons[m.name] = f"size {sizes[m.name]:.2f}, {est.reason} (fitness {est.fitness:.2f})"
            if not est.accepted or est.T_camera_object is None:
                continue
            scores[m.name] = float(sizes[m.name] * est.fitness)
            # accepted candidates compete on the cost (the free-space check, a gate of the
            # pose, was passed)
            T = est.T_camera_object.matrix
            if cfg.scoring == "scene":
                cost, why = _scene_cost(m, T, view, sigma, plane, frame, pcfg, cfg)
            else:
                cost, why = _rays_cost(m, T, est.free_space, view, sigma, sizes[m.name], pcfg)
            reasons[m.name] += f", {why}"
            if best is None or cost < best[0]:
                best = (cost, est)
        return best

    gated = [m for m in ranked if sizes[m.name] >= cfg.min_size_score]
    best = compete(gated[: cfg.max_candidates])
    more = gated[cfg.max_candidates : cfg.max_candidates + cfg.extra_candidates]
    if cfg.scoring == "scene" and more and (best is None or best[0] > cfg.extend_above):
        # a doubtful answer: the right model may have ranked just below (a split or
        # contaminated segment's size cue), so the next ones compete too
        extra = compete(more)
        if extra is not None and (best is None or extra[0] < best[0]):
            best = extra
    if best is None:
        return Identification(UNKNOWN, 0.0, None, scores, reasons)
    est = best[1]
    return Identification(est.object_name, scores[est.object_name], est, scores, reasons)
