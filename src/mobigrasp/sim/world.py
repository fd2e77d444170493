"""SimWorld: a compiled DORA scene with physics stepping, settling, poses and rendering."""

from __future__ import annotations

import time as _time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.errors import SimulationError
from mobigrasp.geometry import RigidTransform
from mobigrasp.objects.model import ObjectModel
from mobigrasp.robot.specs import DoraSpec
from mobigrasp.sim.camera import intrinsics_for_mode
from mobigrasp.sim.dora import ARM_JOINTS, BASE_JOINTS
from mobigrasp.sim.render import FrameRenderer, SimFrame
from mobigrasp.sim.scene import (
    CAMERA_NAME,
    RIGHT_CAMERA_NAME,
    WRIST_CAMERA_NAME,
    SceneConfig,
    build_spec,
    resolve_objects,
)
from mobigrasp.sim.stereo import stereo_depth

__all__ = ["SimWorld"]


class SimWorld:
    """DORA, a table and objects in MuJoCo, with the fixed ZED2 camera.

    Args:
        config: the scene (default :class:`SceneConfig`).
        objects: the object models; default: ``resolve_objects(config.objects, library)``.
        placements: object name -> ``T_world_object`` (4, 4) to use instead of a random pose.
        dora: the robot's specification (default :class:`DoraSpec`).
        settle: step physics until the objects rest (at most ``config.settle_time``).
        realtime: :meth:`step` sleeps so simulated time keeps pace with the wall clock.
        penetration_tol: objects interpenetrating anything deeper than this [m] are lifted
            out (with a warning) before settling.
        library: object library root for ``config.objects`` (default: the library's default).

    Attributes:
        model, data: MuJoCo's compiled model and state. robot: the :class:`SimRobot` (None
        without robot). object_names: the objects, in scene order. step_hooks: callables run
        after every physics step (after the robot's own), e.g. a
        :class:`~mobigrasp.sim.meter.MotionMeter`.
    """

    def __init__(
        self,
        config: SceneConfig | None = None,
        objects: Sequence[ObjectModel] | None = None,
        *,
        placements: Mapping[str, ArrayLike] | None = None,
        dora: DoraSpec | None = None,
        settle: bool = True,
        realtime: bool = False,
        penetration_tol: float = 0.002,
        library: str | Path | None = None,
    ) -> None:
        self.config = config or SceneConfig()
        self.dora = dora or DoraSpec()
        models = list(resolve_objects(self.config.objects, library) if objects is None else objects)
        self.spec, self.initial_poses = build_spec(
            self.config, models, placements=placements, dora=self.dora
        )
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.object_names = tuple(m.name for m in models)
        self.objects = {m.name: m for m in models}
        self.realtime = realtime
        self.step_hooks: list[Callable[[], None]] = []
        self._wall0: float | None = None
        self._sim0 = 0.0
        self._rng = np.random.default_rng(self.config.seed + 7919)
        self._obj_body = {
            n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, n) for n in self.object_names
        }
        self._init_robot_state()
        self.robot = None
        if self.config.robot:
            from mobigrasp.sim.robot import SimRobot

            self.robot = SimRobot(self)
        labels = (*self.object_names, "table", *(("robot",) if self.config.robot else ()))
        self._renderer = FrameRenderer(self.model, self._geom_labels(labels), labels)
        self.fix_penetrations(penetration_tol)
        if settle:
            self.settle(self.config.settle_time)

    # --- construction helpers ----------------------------------------------------------------
    def _init_robot_state(self) -> None:
        if not self.config.robot:
            mujoco.mj_forward(self.model, self.data)
            return
        x, y, yaw = self.config.robot_pose
        for name, value in zip((*BASE_JOINTS, *ARM_JOINTS), (x, y, yaw, *self.config.arm_q)):
            # data, not model.qpos0: MuJoCo places hinge/slide bodies at qpos - qpos0
            self.data.qpos[self.model.joint(name).qposadr[0]] = value
        from mobigrasp.sim.rg6 import RG6Names, set_opening

        set_opening(self.model, self.data, RG6Names.with_prefix("rg6/"), self.config.gripper_width)

    def _geom_labels(self, labels: tuple[str, ...]) -> NDArray[np.int32]:
        m = self.model
        root_label = {
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n): i + 1
            for i, n in enumerate(labels)
            if n != "robot"
        }
        if "robot" in labels:
            root_label[m.body("base").id] = labels.index("robot") + 1
        roots = m.body_rootid[m.geom_bodyid]
        return np.array([root_label.get(int(r), 0) for r in roots], dtype=np.int32)

    def fix_penetrations(self, tol: float = 0.002, iterations: int = 10) -> list[str]:
        """Lift objects that interpenetrate anything deeper than ``tol`` [m]; warns per object.

        Returns the names of the objects that were moved.
        """
        moved: list[str] = []
        m, d = self.model, self.data
        body_to_obj = {b: n for n, b in self._obj_body.items()}
        for _ in range(iterations):
            mujoco.mj_forward(m, d)
            depth: dict[str, tuple[float, str]] = {}
            for c in d.contact[: d.ncon]:
                b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
                for b, other in ((b1, b2), (b2, b1)):
                    if b in body_to_obj and -c.dist > tol:
                        name = body_to_obj[b]
                        if -c.dist > depth.get(name, (0.0, ""))[0]:
                            depth[name] = (
                                -float(c.dist),
                                m.body(int(m.body_rootid[other])).name or "world",
                            )
            if not depth:
                break
            for name, (pen, touched) in depth.items():
                if name not in moved:
                    warnings.warn(
                        f"object {name!r} interpenetrates {touched!r} by {pen * 1000:.1f} mm; "
                        "lifting it out and letting it settle",
                        stacklevel=3,
                    )
                    moved.append(name)
                adr = m.jnt_qposadr[m.body_jntadr[self._obj_body[name]]]
                d.qpos[adr + 2] += pen + 0.0005
        mujoco.mj_forward(m, d)
        return moved

    # --- stepping ---------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps (the robot's controllers run before each)."""
        if self.realtime and self._wall0 is None:
            self._wall0, self._sim0 = _time.perf_counter(), self.time
        for _ in range(int(n)):
            if self.robot is not None:
                self.robot._control()
            mujoco.mj_step(self.model, self.data)
            if self.robot is not None:
                self.robot._after_step()
            for hook in self.step_hooks:
                hook()
        if self.realtime and self._wall0 is not None:
            ahead = (self.time - self._sim0) - (_time.perf_counter() - self._wall0)
            if ahead > 0:
                _time.sleep(ahead)

    def object_speed(self) -> float:
        """Largest linear speed [m/s] of any object (0 without objects)."""
        m, d = self.model, self.data
        adr = [m.jnt_dofadr[m.body_jntadr[b]] for b in self._obj_body.values()]
        speeds = [np.linalg.norm(d.qvel[a : a + 3]) for a in adr]
        return float(max(speeds, default=0.0))

    def settle(self, max_time: float = 1.5, speed_tol: float = 0.003) -> float:
        """Step until every object moves slower than ``speed_tol`` [m/s] for 0.1 s, or for
        ``max_time`` [s]. Returns the time spent [s]."""
        t0, quiet = self.time, 0.0
        chunk = max(1, round(0.02 / self.dt))
        while self.time - t0 < max_time:
            self.step(chunk)
            quiet = quiet + chunk * self.dt if self.object_speed() < speed_tol else 0.0
            if quiet >= 0.1:
                break
        return self.time - t0

    # --- poses ------------------------------------------------------------------------------
    def T_world_body(self, body: str) -> RigidTransform:
        """Pose ``T_world_<body>`` of any body of the model."""
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, body)
        if i < 0:
            raise SimulationError(f"no body {body!r}; objects: {', '.join(self.object_names)}")
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[i].reshape(3, 3)
        T[:3, 3] = self.data.xpos[i]
        return RigidTransform.from_matrix_projected(T, "world", body)

    def T_world_object(self, name: str) -> RigidTransform:
        """Pose of object ``name`` (its model frame) in the world."""
        if name not in self._obj_body:
            raise SimulationError(f"no object {name!r}; objects: {', '.join(self.object_names)}")
        return self.T_world_body(name)

    @property
    def T_world_base(self) -> RigidTransform:
        return self.T_world_body("base")

    @property
    def T_world_camera(self) -> RigidTransform:
        """The fixed camera's OpenCV frame in the world."""
        return self.camera_pose(CAMERA_NAME)

    def camera_pose(self, camera: str = CAMERA_NAME) -> RigidTransform:
        """``T_world_<camera>`` (OpenCV frame) of ``zed2``, ``zed2_right`` or ``wrist``."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        return self._renderer.T_world_camera(self.data, camera)

    # --- rendering --------------------------------------------------------------------------
    def render(
        self,
        mode: str | None = None,
        *,
        camera: str = CAMERA_NAME,
        depth: bool = True,
        segmentation: bool = True,
        data: mujoco.MjData | None = None,
    ) -> SimFrame:
        """Render ``camera`` (the fixed ``zed2`` or the ``wrist`` camera) at ``mode`` (default
        the camera config's) with ground truth.

        Depth comes from the config's ``depth_source``: the noise model, or for the fixed
        camera with ``stereo`` a right-eye render and StereoSGBM. ``data``: render this copy
        of the state instead of the world's own (the digital twin renders a snapshot while
        another thread steps the world); the ground-truth poses are still the world's.
        """
        d = self.data if data is None else data
        if camera == WRIST_CAMERA_NAME:
            wc = self.config.wrist_camera
            hfov, noise, source, default_mode = wc.hfov_deg, wc.noise, "model", wc.mode
        else:
            cam = self.config.camera
            hfov, noise, source, default_mode = cam.hfov_deg, cam.noise, cam.depth_source, cam.mode
        K = intrinsics_for_mode(mode or default_mode, hfov)
        mujoco.mj_forward(self.model, d)
        rgb, dn, dt, ids = self._renderer.render(
            d, camera, K, noise, self._rng, depth=depth, segmentation=segmentation
        )
        if depth and source == "stereo" and camera == CAMERA_NAME:
            right = self._renderer.render_rgb(d, RIGHT_CAMERA_NAME, K)
            dn = stereo_depth(
                rgb, right, K, noise.baseline, min_depth=noise.min_depth, max_depth=noise.max_depth
            )
        T_cw = self._renderer.T_world_camera(d, camera).inverse()
        H, W = rgb.shape[:2]
        nan = np.full((H, W), np.nan, np.float32)
        return SimFrame(
            rgb=rgb,
            depth=dn if dn is not None else nan,
            depth_true=dt if dt is not None else nan,
            intrinsics=K,
            instance_ids=ids if ids is not None else np.zeros((H, W), np.int32),
            labels=self._renderer.labels,
            T_camera_world=T_cw,
            T_camera_base=(T_cw @ self.T_world_base.renamed(child="base"))
            if self.config.robot
            else None,
            T_camera_objects={n: T_cw @ self.T_world_object(n) for n in self.object_names},
            time=float(d.time),
            mode=f"{W}x{H}",
            camera=camera,
        )

    def render_overview(
        self,
        width: int = 1280,
        height: int = 720,
        *,
        azimuth: float = -130.0,
        elevation: float = -30.0,
        distance: float | None = None,
    ) -> NDArray[np.uint8]:
        """(H, W, 3) uint8 view of the whole scene from a free camera."""
        mujoco.mj_forward(self.model, self.data)
        cam = mujoco.MjvCamera()
        t = self.config.table
        cam.lookat[:] = [t.center[0], t.center[1] - 0.4, 0.5]
        cam.distance = distance or 4.0
        cam.azimuth, cam.elevation = azimuth, elevation
        r = self._renderer.renderer(width, height)
        r.update_scene(self.data, camera=cam)
        return r.render().copy()

    def close(self) -> None:
        """Free the renderers (GL contexts)."""
        self._renderer.close()

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
