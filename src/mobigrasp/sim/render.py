"""Rendering the fixed camera: RGB, noisy depth, ground-truth instance masks and poses."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import SimulationError
from mobigrasp.geometry import RigidTransform
from mobigrasp.sim.camera import (
    CV_FROM_MJ,
    CameraIntrinsics,
    DepthNoiseConfig,
    apply_depth_noise,
)

__all__ = ["FrameRenderer", "SimFrame"]


@dataclass(frozen=True)
class SimFrame:
    """One rendered camera frame with its ground truth.

    Attributes:
        rgb: (H, W, 3) uint8.
        depth: (H, W) float32 [m] z-depth with stereo noise, NaN where invalid.
        depth_true: (H, W) float32 [m] exact z-depth (no noise, no invalidation).
        intrinsics: pinhole intrinsics of the image (OpenCV convention).
        instance_ids: (H, W) int32; 0 background (floor, sky), ``k`` is ``labels[k - 1]``.
        labels: instance names: the objects, then ``table`` and ``robot``.
        T_camera_world: world pose in the camera frame.
        T_camera_base: robot base pose in the camera frame (None without robot).
        T_camera_objects: object name -> ``T_camera_<name>``.
        time: simulation time [s]. mode: camera mode ``WxH``. camera: camera name.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    depth_true: NDArray[np.float32]
    intrinsics: CameraIntrinsics
    instance_ids: NDArray[np.int32]
    labels: tuple[str, ...]
    T_camera_world: RigidTransform
    T_camera_base: RigidTransform | None
    T_camera_objects: dict[str, RigidTransform] = field(default_factory=dict)
    time: float = 0.0
    mode: str = ""
    camera: str = "zed2"

    def mask(self, label: str) -> NDArray[np.bool_]:
        """(H, W) bool mask of one instance (object name, ``table`` or ``robot``)."""
        if label not in self.labels:
            raise SimulationError(
                f"no instance {label!r} in the frame; have {', '.join(self.labels)}"
            )
        return self.instance_ids == self.labels.index(label) + 1

    @property
    def masks(self) -> dict[str, NDArray[np.bool_]]:
        """Instance name -> (H, W) bool mask, for every label (possibly empty masks)."""
        return {name: self.instance_ids == i + 1 for i, name in enumerate(self.labels)}


class FrameRenderer:
    """Renders the named cameras of a compiled model at any ZED2 mode (renderers cached).

    Args:
        model: the compiled scene.
        geom_labels: (ngeom,) int32 instance id of every geom (0 = background).
        labels: instance names, ``labels[k - 1]`` for id ``k``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        geom_labels: NDArray[np.int32],
        labels: tuple[str, ...],
    ) -> None:
        self.model = model
        self.geom_labels = np.asarray(geom_labels, np.int32)
        self.labels = labels
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def camera_id(self, camera: str) -> int:
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if i < 0:
            names = [self.model.camera(k).name for k in range(self.model.ncam)]
            raise SimulationError(
                f"the scene has no camera {camera!r}; cameras: {', '.join(names)}"
            )
        return int(i)

    def renderer(self, width: int, height: int) -> mujoco.Renderer:
        key = (width, height)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(self.model, height=height, width=width)
        return self._renderers[key]

    def T_world_camera(self, data: mujoco.MjData, camera: str) -> RigidTransform:
        """The camera's OpenCV frame in the world."""
        i = self.camera_id(camera)
        T = np.eye(4)
        T[:3, :3] = data.cam_xmat[i].reshape(3, 3)
        T[:3, 3] = data.cam_xpos[i]
        return RigidTransform.from_matrix_projected(T @ CV_FROM_MJ, "world", camera)

    def render_rgb(
        self, data: mujoco.MjData, camera: str, K: CameraIntrinsics
    ) -> NDArray[np.uint8]:
        """(H, W, 3) uint8 colour image of ``camera`` with intrinsics ``K``."""
        i = self.camera_id(camera)
        self.model.cam_fovy[i] = K.fovy_deg
        r = self.renderer(K.width, K.height)
        r.update_scene(data, camera=i)
        return r.render().copy()

    def render(
        self,
        data: mujoco.MjData,
        camera: str,
        K: CameraIntrinsics,
        noise: DepthNoiseConfig,
        rng: np.random.Generator,
        *,
        depth: bool = True,
        segmentation: bool = True,
    ) -> tuple[
        NDArray[np.uint8],
        NDArray[np.float32] | None,
        NDArray[np.float32] | None,
        NDArray[np.int32] | None,
    ]:
        """(rgb, noisy depth, exact depth, instance ids); the optional parts are None when not
        asked for."""
        i = self.camera_id(camera)
        rgb = self.render_rgb(data, camera, K)
        r = self.renderer(K.width, K.height)
        depth_true = depth_noisy = ids = None
        if depth:
            r.enable_depth_rendering()
            r.update_scene(data, camera=i)
            depth_true = r.render().astype(np.float32)
            r.disable_depth_rendering()
            depth_noisy = apply_depth_noise(depth_true, K, noise, rng)
        if segmentation:
            r.enable_segmentation_rendering()
            r.update_scene(data, camera=i)
            seg = r.render()
            r.disable_segmentation_rendering()
            obj, typ = seg[:, :, 0], seg[:, :, 1]
            is_geom = (typ == int(mujoco.mjtObj.mjOBJ_GEOM)) & (obj >= 0)
            ids = np.where(is_geom, self.geom_labels[np.clip(obj, 0, None)], 0).astype(np.int32)
        return rgb, depth_noisy, depth_true, ids

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
