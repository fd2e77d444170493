"""6-D pose of a known object from its partial camera-frame cloud, with named presets.

- ``thesis``: the thesis' recipe, kept for comparison: RANSAC on FPFH features (Open3D) at voxel
  sizes 0.1 / 0.05 / 0.025 / 0.01 m with maximum correspondence distances 0.3 / 0.2 / 0.07 /
  0.05 m and 10000 iterations each, the result of lowest inlier RMSE kept, then six
  point-to-point ICP passes with thresholds 0.5 / 2^k m, k = 0..5 (model registered to the view).
- ``default``: the object rests on the support plane. For each stable resting pose of the model
  and a grid of yaw angles (36), the model's camera-facing surface is centred on the view in
  the plane and the hypothesis is scored by the truncated distance of the view to the model
  plus the share of the model that would hide surfaces the camera sees (all hypotheses in one
  vectorised pass). The best few (two resting poses, two yaws each, then the other resting
  poses) are refined by point-to-plane ICP with a Tukey kernel scaled to the stereo noise at
  the view's depth, registering the partial view into the model. All of them are then
  refined along the camera rays at once (:mod:`mobigrasp.perception.pose_refine`: the residual
  is the depth difference along each pixel's ray, the stereo camera's own noise model, and a
  ray that misses the model pulls it back over the view), and the one whose depths best
  explain the view, hiding nothing the camera sees, wins. Symmetric objects
  skip the yaw search about their axis. Without a plane, the hypotheses are the 24 axis
  permutations of the principal axes.

Both presets end with the same check: ``fitness`` (fraction of view points within
``inlier_distance`` of the posed model) and ``rmse`` of those inliers; an estimate outside the
thresholds is returned with ``accepted=False`` and the reason, and must not be used.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.geometry import RigidTransform
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.pose_config import PoseConfig, PoseEstimate, pose_preset
from mobigrasp.perception.pose_recipes import _estimate_default, _estimate_thesis
from mobigrasp.perception.pose_scoring import (
    _model_data,
    _subsample,
    free_space_violation,
    noise_sigma,
    score_pose,
)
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
        T: NDArray[np.float64] | None,
        fit: float,
        rmse: float,
        ok: bool,
        why: str,
        viol: float = 0.0,
    ) -> PoseEstimate:
        tf = (
            None if T is None else RigidTransform.from_matrix_projected(T, camera_frame, model.name)
        )
        dt = time.perf_counter() - t0
        return PoseEstimate(tf, fit, rmse, ok, why, cfg.method, dt, model.name, viol)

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
    viol = 0.0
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
        return result(T, fit, rmse, False, "rejected: " + "; ".join(problems), viol)
    return result(T, fit, rmse, True, "accepted", viol)
