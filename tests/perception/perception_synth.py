"""Synthetic depth renders for the perception tests (z-buffered surface samples)."""

from __future__ import annotations

import numpy as np

from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import CameraIntrinsics


def render_depth(
    intr: CameraIntrinsics,
    plane_point: np.ndarray | None,
    plane_normal: np.ndarray | None,
    objects: list[tuple[ObjectModel, np.ndarray]],
    *,
    noise: float = 0.0,
    seed: int = 0,
    density: int = 200_000,
) -> np.ndarray:
    """(H, W) float32 depth [m] of a plane and posed meshes (T_camera_object), z-buffered by
    splatting dense surface samples (NaN where nothing is seen)."""
    import trimesh

    rng = np.random.default_rng(seed)
    H, W = intr.height, intr.width
    depth = np.full((H, W), np.inf)
    if plane_point is not None and plane_normal is not None:
        v, u = np.mgrid[0:H, 0:W]
        rays = intr.backproject(u, v, np.ones((H, W)))
        denom = rays @ plane_normal
        with np.errstate(divide="ignore", invalid="ignore"):
            z = (plane_point @ plane_normal) / denom
        depth = np.where(np.isfinite(z) & (z > 0), z, np.inf)
    for model, T in objects:
        mesh = trimesh.Trimesh(np.array(model.vertices), np.array(model.faces), process=False)
        pts, _ = trimesh.sample.sample_surface(mesh, density, seed=int(rng.integers(1 << 30)))
        pc = pts @ T[:3, :3].T + T[:3, 3]
        uv = np.round(intr.project(pc)).astype(int)
        ok = (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H) & (pc[:, 2] > 0)
        flat = uv[ok, 1] * W + uv[ok, 0]
        d = depth.ravel()
        np.minimum.at(d, flat, pc[ok, 2])
        depth = d.reshape(H, W)
    depth = np.where(np.isfinite(depth), depth, np.nan)
    if noise > 0:
        depth = depth + rng.normal(0.0, noise, depth.shape) * depth**2
    return depth.astype(np.float32)


def table_scene_pose(
    model: ObjectModel,
    *,
    x: float,
    y: float,
    yaw: float,
    rest: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A camera 0.7 m above a table looking down 50 deg; returns plane point, plane normal
    (camera frame) and T_camera_object of ``model`` resting on the table at (x, y, yaw)."""
    from scipy.spatial.transform import Rotation

    tilt = np.radians(50.0)
    # T_camera_table: table z up; camera looks along +z_cam, tilted down
    R_ct = Rotation.from_euler("x", np.pi / 2 + tilt).as_matrix()
    t_ct = np.array([0.0, 0.0, 0.0])
    T_ct = np.eye(4)
    T_ct[:3, :3] = R_ct
    # the table origin 0.9 m in front of the camera along its axis
    T_ct[:3, 3] = t_ct + np.array([0.0, 0.0, 0.9])
    T_to = np.eye(4)
    if rest is not None:
        T_to = rest.copy()
    else:
        T_to[2, 3] = -model.bounds[0, 2]
    Rz = Rotation.from_euler("z", yaw).as_matrix()
    T_to[:3, :3] = Rz @ T_to[:3, :3]
    T_to[:3, 3] = Rz @ T_to[:3, 3] + [x, y, 0.0]
    n = T_ct[:3, 2]
    return T_ct[:3, 3], n, T_ct @ T_to
