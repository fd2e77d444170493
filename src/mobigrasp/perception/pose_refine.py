"""Pose refinement along the camera rays: the stereo camera's noise model in the residual.

A stereo camera measures depth along each pixel's ray, with noise that grows with the square
of the depth (``sigma_z = c z^2``, :func:`~mobigrasp.perception.pose_scoring.noise_sigma`). ICP
with nearest-point correspondences treats that noise as if it were isotropic: on a small object
far away (a 3 cm box at 2 m sees about 15 mm of noise per pixel) the noisy points reach past
the face they belong to and are matched to the wrong face, which biases the pose. Here each view
point keeps its own pixel: the posed model's mesh is ray cast along the ray through the point
(Open3D's ``RaycastingScene``), and the residual is the difference of the two depths along that
ray, weighted by ``1 / sigma^2`` of that depth and passed through a Tukey kernel at
``kernel_sigmas x sigma``. Gauss-Newton on the 6-D twist (rotations about the hit points'
centroid) then moves the model to explain the measured depths.

Rays that miss the posed model carry no residual, so the refinement needs a start inside the
basin (the ICP of :mod:`mobigrasp.perception.pose_recipes` gives it) and keeps the silhouette
only through that start; a step that leaves fewer than ``min_hits`` rays on the model stops it,
and the pose of lowest cost seen is returned. :func:`ray_cost` is the same loss as a score: it
ranks the refined candidates and the identities of a segment.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobigrasp.objects.model import ObjectModel

__all__ = ["ray_cost", "ray_refine"]

_SCENES: dict[int, tuple[ObjectModel, Any]] = {}


def _raycaster(model: ObjectModel) -> Any:
    """The model's mesh in an Open3D ``RaycastingScene`` (object frame), cached per model."""
    hit = _SCENES.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1]
    import open3d as o3d

    mesh = model.to_trimesh()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor.from_numpy(np.ascontiguousarray(mesh.vertices, np.float32)),
        o3d.core.Tensor.from_numpy(np.ascontiguousarray(mesh.faces, np.uint32)),
    )
    if len(_SCENES) > 64:
        _SCENES.clear()
    _SCENES[id(model)] = (model, scene)
    return scene


def _rotation(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix of the rotation vector ``w`` (3,) [rad] (Rodrigues)."""
    a = float(np.linalg.norm(w))
    if a < 1e-12:
        return np.eye(3)
    k = w / a
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(a) * K + (1.0 - np.cos(a)) * (K @ K)


def _cast(
    scene: Any, dirs: NDArray[np.float64], T: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hit depths (N,) [m] (inf: miss) along the camera rays ``dirs`` (N, 3) on the mesh posed
    at T_camera_object, and the hit faces' normals (N, 3) in the camera frame."""
    import open3d as o3d

    R, t = T[:3, :3], T[:3, 3]
    rays = np.empty((len(dirs), 6), np.float32)
    rays[:, :3] = -t @ R  # the camera centre in the object frame
    rays[:, 3:] = dirs @ R
    ans = scene.cast_rays(o3d.core.Tensor.from_numpy(rays))
    return ans["t_hit"].numpy().astype(float), ans["primitive_normals"].numpy() @ R.T


def _tukey(r: NDArray[np.float64], k: NDArray[np.float64]) -> float:
    """Mean Tukey loss in [0, 1] of residuals r against kernels k (NaN / inf residual: 1)."""
    u = np.minimum(np.nan_to_num(np.abs(r) / k, nan=1.0, posinf=1.0), 1.0)
    return float(np.mean(1.0 - (1.0 - u**2) ** 3))


def _view_rays(
    points_camera: NDArray[np.float64],
    sigma: NDArray[np.float64],
    kernel_sigmas: float,
    min_kernel: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Distances (N,) [m] of the view points (N, 3) from the camera centre, their unit ray
    directions (N, 3) and Tukey kernels (N,) [m] from their depth noise ``sigma`` (N,)."""
    q = np.asarray(points_camera, dtype=float)
    ray_len = np.linalg.norm(q, axis=1)
    dirs = q / np.maximum(ray_len, 1e-9)[:, None]
    k = np.maximum(kernel_sigmas * np.asarray(sigma, dtype=float), min_kernel)
    return ray_len, dirs, k


def ray_refine(
    model: ObjectModel,
    points_camera: NDArray[np.float64],
    T_camera_object: NDArray[np.float64],
    sigma: NDArray[np.float64],
    *,
    iterations: int = 4,
    kernel_sigmas: float = 3.0,
    min_kernel: float = 0.004,
    min_hits: int = 20,
    tolerance: float = 1e-4,
    max_step: tuple[float, float] = (0.1, 0.01),
) -> tuple[NDArray[np.float64], float]:
    """Refine ``T_camera_object`` (4, 4) so that the posed mesh explains the view's depths.

    Args:
        model: the object's model (its mesh is ray cast).
        points_camera: view points (N, 3) [m], camera frame (camera centre at the origin).
        T_camera_object: the start, inside the basin of the true pose.
        sigma: (N,) [m] the depth noise of each point.
        iterations: Gauss-Newton steps at most.
        kernel_sigmas: Tukey kernel width in units of each point's ``sigma``, at least
            ``min_kernel`` [m] (model error: a mesh is not the real surface).
        min_hits: fewer rays within the kernel than this ends the refinement.
        tolerance: stop when a step turns less than this [rad] and moves less than this
            times 0.1 m.
        max_step: the largest turn [rad] and shift [m] of one step.

    Returns:
        The pose of lowest cost among the start and every step, and that cost (the mean
        Tukey loss of :func:`ray_cost`).
    """
    scene = _raycaster(model)
    ray_len, dirs, k = _view_rays(points_camera, sigma, kernel_sigmas, min_kernel)
    T = np.array(T_camera_object, dtype=float)
    best: tuple[float, NDArray[np.float64]] | None = None
    for i in range(iterations + 1):
        t_hit, normals = _cast(scene, dirs, T)
        r = t_hit - ray_len  # model depth minus measured depth along each ray [m]
        cost = _tukey(r, k)
        if best is None or cost < best[0]:
            best = (cost, T)
        use = np.isfinite(r) & (np.abs(r) < k)
        if i == iterations or use.sum() < min_hits:
            break
        n, d = normals[use], dirs[use]
        cos = np.einsum("ij,ij->i", n, d)
        n *= np.where(cos > 0.0, -1.0, 1.0)[:, None]  # face the camera: n . d < 0
        cos = -np.maximum(np.abs(cos), 0.2)  # grazing hits: bounded sensitivity
        m = d * t_hit[use, None]
        c = m.mean(axis=0)
        p = m - c
        # moving the surface by delta changes the hit depth by (n . delta) / (n . d)
        J = np.empty((len(p), 6))
        J[:, 0] = p[:, 1] * n[:, 2] - p[:, 2] * n[:, 1]  # (p x n): d(n . (w x p)) / dw
        J[:, 1] = p[:, 2] * n[:, 0] - p[:, 0] * n[:, 2]
        J[:, 2] = p[:, 0] * n[:, 1] - p[:, 1] * n[:, 0]
        J[:, 3:] = n
        J /= cos[:, None]
        ru, ku = r[use], k[use]
        w = (1.0 - (ru / ku) ** 2) ** 2 / (ku / kernel_sigmas) ** 2
        A = (J * w[:, None]).T @ J
        b = -(J * w[:, None]).T @ ru
        try:
            x = np.linalg.solve(A + 1e-9 * np.trace(A) * np.eye(6), b)
        except np.linalg.LinAlgError:
            break
        turn, shift = float(np.linalg.norm(x[:3])), float(np.linalg.norm(x[3:]))
        x[:3] *= min(1.0, max_step[0] / max(turn, 1e-12))
        x[3:] *= min(1.0, max_step[1] / max(shift, 1e-12))
        Rd = _rotation(x[:3])
        T_new = np.eye(4)
        T_new[:3, :3] = Rd @ T[:3, :3]
        T_new[:3, 3] = Rd @ (T[:3, 3] - c) + c + x[3:]
        T = T_new
        if turn < tolerance and shift < 0.1 * tolerance:
            break
    assert best is not None
    return best[1], best[0]


def ray_cost(
    model: ObjectModel,
    points_camera: NDArray[np.float64],
    T_camera_object: NDArray[np.float64],
    sigma: NDArray[np.float64],
    *,
    kernel_sigmas: float = 3.0,
    min_kernel: float = 0.004,
) -> float:
    """Mean Tukey loss in [0, 1] of the view's depths against the posed mesh along each ray:
    0 when every measured depth is where the model says, 1 for a ray that misses the model or
    is more than the kernel off. Lower is better."""
    ray_len, dirs, k = _view_rays(points_camera, sigma, kernel_sigmas, min_kernel)
    t_hit, _ = _cast(_raycaster(model), dirs, T_camera_object)
    return _tukey(t_hit - ray_len, k)
