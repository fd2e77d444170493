"""Scene configuration and building: floor, table, DORA with its RG6, objects, the ZED2 camera.

World frame: z up, origin on the floor below the table centre by default. The scene is built
with ``mujoco.MjSpec`` from a :class:`SceneConfig` (TOML-loadable with
:func:`mobigrasp.config.load_toml`; unknown keys are refused naming the key) and a seed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds, choices, load_toml
from mobigrasp.errors import SimulationError
from mobigrasp.geometry import quaternion_from_matrix
from mobigrasp.objects.model import ObjectModel
from mobigrasp.robot.specs import DoraSpec
from mobigrasp.sim.camera import (
    CV_FROM_MJ,
    CameraConfig,
    WristCameraConfig,
    intrinsics_for_mode,
    look_at,
)
from mobigrasp.sim.convex import ConvexConfig
from mobigrasp.sim.dora import WORLD_CONAFFINITY, WORLD_CONTYPE, add_dora
from mobigrasp.sim.objects import add_object_body, place_on_table
from mobigrasp.sim.physics import ContactSettings, apply_options

__all__ = [
    "CAMERA_NAME",
    "DEFAULT_ARM_Q",
    "RIGHT_CAMERA_NAME",
    "WRIST_CAMERA_NAME",
    "SceneConfig",
    "TableConfig",
    "build_spec",
    "load_scene_config",
    "resolve_objects",
]

CAMERA_NAME = "zed2"
RIGHT_CAMERA_NAME = "zed2_right"  # the stereo pair's right eye, baseline along x
WRIST_CAMERA_NAME = "wrist"
DEFAULT_ARM_Q = DoraSpec().q_ready


@dataclass(frozen=True)
class TableConfig:
    """A table: top ``size`` (x, y) [m] at ``height`` [m], centred at ``center`` (x, y) [m]."""

    size: tuple[float, float] = (1.2, 0.8)
    height: float = field(default=0.75, metadata=bounds(0.1, 2.0))
    center: tuple[float, float] = (0.0, 0.0)
    top_thickness: float = field(default=0.04, metadata=bounds(0.005, 0.2))
    friction: float = field(default=0.8, metadata=bounds(0.0, 5.0))


@dataclass(frozen=True)
class SceneConfig:
    """One scene: table, robot pose, objects (library names) placed at random with ``seed``.

    Attributes:
        seed: seeds object placement and depth noise.
        objects: names of library objects to place on the table.
        resting: ``stable`` (trimesh's stable poses) or ``upright`` (as modelled).
        margin: minimum distance of footprints from the table edge [m].
        gap: minimum distance between object footprints [m].
        robot: include DORA.
        robot_pose: (x [m], y [m], yaw [rad]) of the base in the world.
        arm_q: (6,) initial arm joints [rad].
        gripper_width: initial opening [m].
        settle_time: at most this long [s] of physics to let objects come to rest.
        shadows: the key light casts shadows (more realistic; with software EGL rendering
            about 0.35 s more per frame whatever the resolution).
        table, camera, wrist_camera, physics, convex: nested settings.
    """

    seed: int = 0
    objects: tuple[str, ...] = ("box", "bottle", "carton")
    resting: Literal["stable", "upright"] = field(
        default="stable", metadata=choices("stable", "upright")
    )
    margin: float = field(default=0.08, metadata=bounds(0.0, 1.0))
    gap: float = field(default=0.03, metadata=bounds(0.0, 1.0))
    robot: bool = True
    robot_pose: tuple[float, float, float] = (0.0, -0.97, np.pi / 2)
    arm_q: tuple[float, ...] = DEFAULT_ARM_Q
    gripper_width: float = field(default=0.10, metadata=bounds(0.0, 0.16))
    settle_time: float = field(default=1.5, metadata=bounds(0.0, 30.0))
    shadows: bool = False
    table: TableConfig = field(default_factory=TableConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    wrist_camera: WristCameraConfig = field(default_factory=WristCameraConfig)
    physics: ContactSettings = field(default_factory=ContactSettings)
    convex: ConvexConfig = field(default_factory=ConvexConfig)

    def __post_init__(self) -> None:
        if len(self.arm_q) != 6:
            raise SimulationError(f"arm_q needs 6 joint values, got {len(self.arm_q)}")
        if len(self.robot_pose) != 3:
            raise SimulationError("robot_pose is (x, y, yaw)")


def load_scene_config(path: str | Path) -> SceneConfig:
    """A SceneConfig from a TOML file (top-level keys; nested tables for table, camera, ...)."""
    return load_toml(SceneConfig, path)


def resolve_objects(
    names: Sequence[str], library_root: str | Path | None = None
) -> list[ObjectModel]:
    """Object models for names: from the object library at ``library_root`` (default: the
    library's default root, when it exists) if it holds the name, else the thesis' primitives
    (box, bottle, carton, medicine_box). Unknown names raise UnknownObjectError."""
    from mobigrasp.errors import UnknownObjectError
    from mobigrasp.objects.library import ObjectLibrary, default_root
    from mobigrasp.objects.primitives import THESIS_OBJECTS, thesis_object

    root = Path(library_root) if library_root is not None else default_root()
    library = ObjectLibrary(root) if root.is_dir() else None
    out = []
    for n in names:
        if library is not None and n in library:
            out.append(library.load(n))
        elif n in THESIS_OBJECTS:
            out.append(thesis_object(n))
        else:
            have = sorted(set(THESIS_OBJECTS) | set(library.names() if library else []))
            raise UnknownObjectError(
                f"no object {n!r} in the library at {root} nor among the thesis' primitives; "
                f"known: {', '.join(have)}"
            )
    return out


def _add_table(spec: mujoco.MjSpec, t: TableConfig) -> None:
    sx, sy = t.size
    body = spec.worldbody.add_body(name="table", pos=[t.center[0], t.center[1], 0.0])
    top = body.add_geom(
        name="table_top",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[sx / 2, sy / 2, t.top_thickness / 2],
        pos=[0, 0, t.height - t.top_thickness / 2],
        rgba=[0.72, 0.6, 0.45, 1],
        friction=[t.friction, 0.01, 0.0001],
    )
    top.contype, top.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY
    leg_h = t.height - t.top_thickness
    for i, (lx, ly) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        leg = body.add_geom(
            name=f"table_leg{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.025, 0.025, leg_h / 2],
            pos=[lx * (sx / 2 - 0.05), ly * (sy / 2 - 0.05), leg_h / 2],
            rgba=[0.4, 0.33, 0.25, 1],
        )
        leg.contype, leg.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY


def _add_environment(spec: mujoco.MjSpec, shadows: bool) -> None:
    tex = spec.add_texture(
        name="floor",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.55, 0.55, 0.57],
        rgb2=[0.45, 0.45, 0.47],
        width=256,
        height=256,
    )
    mat = spec.add_material(name="floor", texrepeat=[8, 8])
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    floor = spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[6, 6, 0.05], material="floor"
    )
    floor.contype, floor.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY
    spec.worldbody.add_light(
        name="key", pos=[1.0, -1.0, 3.5], dir=[-0.2, 0.2, -1.0], castshadow=shadows
    )
    spec.worldbody.add_light(
        name="fill", pos=[-2.0, 1.5, 3.0], dir=[0.5, -0.3, -1.0], castshadow=False
    )
    spec.visual.quality.shadowsize = 2048
    spec.visual.global_.offwidth = 2208
    spec.visual.global_.offheight = 1242
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 50.0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]


def _mj_camera(
    body: mujoco.MjsBody, name: str, T_parent_cv: NDArray[np.float64], fovy: float
) -> None:
    T_mj = T_parent_cv @ CV_FROM_MJ
    body.add_camera(
        name=name,
        pos=[float(v) for v in T_mj[:3, 3]],
        quat=[float(v) for v in quaternion_from_matrix(T_mj[:3, :3])],
        fovy=fovy,
    )


def _add_cameras(spec: mujoco.MjSpec, c: CameraConfig) -> None:
    T_world_cv = look_at(c.position, c.target, c.up).matrix
    fovy = intrinsics_for_mode(c.mode, c.hfov_deg).fovy_deg
    _mj_camera(spec.worldbody, CAMERA_NAME, T_world_cv, fovy)
    T_right = T_world_cv.copy()
    T_right[:3, 3] += T_world_cv[:3, 0] * c.noise.baseline
    _mj_camera(spec.worldbody, RIGHT_CAMERA_NAME, T_right, fovy)


def _add_wrist_camera(flange: mujoco.MjsBody, c: WristCameraConfig) -> None:
    t = np.radians(c.tilt_deg)
    T = np.eye(4)
    T[:3, :3] = np.array(
        [[1.0, 0.0, 0.0], [0.0, np.cos(t), -np.sin(t)], [0.0, np.sin(t), np.cos(t)]]
    )
    T[:3, 3] = c.position
    _mj_camera(flange, WRIST_CAMERA_NAME, T, intrinsics_for_mode(c.mode, c.hfov_deg).fovy_deg)


def build_spec(
    config: SceneConfig,
    objects: Sequence[ObjectModel],
    *,
    placements: Mapping[str, ArrayLike] | None = None,
    dora: DoraSpec | None = None,
) -> tuple[mujoco.MjSpec, dict[str, NDArray[np.float64]]]:
    """The scene's spec and the initial ``T_world_object`` (4, 4) of each object.

    Objects named in ``placements`` take that pose as given (it may interpenetrate the table;
    :class:`~mobigrasp.sim.SimWorld` lifts and settles such objects with a warning); the others
    are placed at random in stable resting poses with ``config.seed``.
    """
    names = [m.name for m in objects]
    if len(set(names)) != len(names):
        raise SimulationError(f"object names must be unique in a scene, got {names}")
    placements = dict(placements or {})
    unknown = sorted(set(placements) - set(names))
    if unknown:
        raise SimulationError(f"placements for objects not in the scene: {', '.join(unknown)}")
    spec = mujoco.MjSpec()
    spec.modelname = "dora_scene"
    spec.compiler.degree = False
    apply_options(spec, config.physics)
    _add_environment(spec, config.shadows)
    _add_table(spec, config.table)
    if config.robot:
        flange = add_dora(spec, dora)
        from mobigrasp.sim.rg6 import add_rg6

        add_rg6(flange, spec, prefix="rg6/", contact=config.physics)
        _add_wrist_camera(flange, config.wrist_camera)
    rng = np.random.default_rng(config.seed)
    free = [m for m in objects if m.name not in placements]
    t = config.table
    random_poses = place_on_table(
        free,
        rng,
        table_center=t.center,
        table_size=t.size,
        table_height=t.height,
        margin=config.margin,
        gap=config.gap,
        resting=config.resting,
    )
    poses = {m.name: T for m, T in zip(free, random_poses)}
    for name, T in placements.items():
        T = np.asarray(T, float)
        if T.shape != (4, 4):
            raise SimulationError(f"placement of {name!r} must be a (4, 4) matrix, got {T.shape}")
        poses[name] = T
    for i, m in enumerate(objects):
        add_object_body(
            spec, m, poses[m.name], index=i, convex=config.convex, contact=config.physics
        )
    _add_cameras(spec, config.camera)
    return spec, poses
