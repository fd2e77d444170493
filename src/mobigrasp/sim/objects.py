"""Library objects as MuJoCo free bodies: mass, inertia, friction, convex collision parts,
stable resting poses and non-overlapping random placement on a table."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import mujoco
import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import SimulationError
from mobigrasp.geometry import quaternion_from_matrix
from mobigrasp.objects.model import ObjectModel
from mobigrasp.sim.convex import ConvexConfig, convex_parts
from mobigrasp.sim.physics import ContactSettings, set_object_contact

__all__ = ["add_object_body", "place_on_table", "resting_pose"]

_PALETTE = np.array(
    [
        [0.85, 0.30, 0.25],
        [0.25, 0.55, 0.85],
        [0.95, 0.75, 0.20],
        [0.35, 0.70, 0.35],
        [0.65, 0.40, 0.75],
        [0.95, 0.55, 0.20],
        [0.30, 0.75, 0.75],
        [0.80, 0.45, 0.55],
    ]
)


def add_object_body(
    spec: mujoco.MjSpec,
    model: ObjectModel,
    T_world_object: NDArray[np.float64],
    *,
    body_name: str | None = None,
    index: int = 0,
    convex: ConvexConfig | None = None,
    contact: ContactSettings | None = None,
) -> mujoco.MjsBody:
    """Add ``model`` as a free body at ``T_world_object`` (4, 4) [m].

    The body frame is the object frame. Its inertial comes from ``model.physical`` (mass,
    centre of mass, inertia about it); the visual mesh is the model's mesh (group 1, no
    contacts) and collisions use its convex parts (group 3, hidden), with the object's friction.
    """
    name = body_name or model.name
    body = spec.worldbody.add_body(
        name=name,
        pos=[float(v) for v in T_world_object[:3, 3]],
        quat=[float(v) for v in quaternion_from_matrix(T_world_object[:3, :3])],
    )
    body.add_freejoint(name=f"{name}/free")
    phys = model.physical
    I = np.asarray(phys.inertia, float)
    body.mass = float(phys.mass)
    body.ipos = [float(v) for v in phys.center_of_mass]
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    body.explicitinertial = True
    vis = spec.add_mesh(name=f"{name}/visual")
    vis.uservert = np.asarray(model.vertices, float).ravel().tolist()
    vis.userface = np.asarray(model.faces, np.int64).ravel().tolist()
    vis.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    rgb = _PALETTE[index % len(_PALETTE)]
    g = body.add_geom(
        name=f"{name}/visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=f"{name}/visual",
        rgba=[*rgb.tolist(), 1.0],
        group=1,
        mass=0.0,
    )
    g.contype, g.conaffinity = 0, 0
    for k, (v, f) in enumerate(convex_parts(model.vertices, model.faces, convex)):
        mesh = spec.add_mesh(name=f"{name}/collision{k}")
        mesh.uservert = v.ravel().tolist()
        mesh.userface = f.ravel().tolist()
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        cg = body.add_geom(
            name=f"{name}/collision{k}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{name}/collision{k}",
            group=3,
            rgba=[*rgb.tolist(), 0.5],
            mass=0.0,
        )
        set_object_contact(cg, phys.friction, contact)
    return body


def resting_pose(
    model: ObjectModel, rng: np.random.Generator, mode: Literal["stable", "upright"] = "stable"
) -> NDArray[np.float64]:
    """A resting pose ``T_table_object`` (4, 4): the object lying on the plane z = 0.

    ``stable``: one of trimesh's quasi-static stable poses (about the model's centre of mass),
    drawn with their probabilities; ``upright``: as modelled (z up), lowered onto z = 0.
    """
    T = np.eye(4)
    if mode == "stable":
        import trimesh.poses

        poses, probs = trimesh.poses.compute_stable_poses(
            model.to_trimesh(), center_mass=np.asarray(model.physical.center_of_mass, float)
        )
        if len(poses):
            p = np.asarray(probs, float)
            T = np.asarray(poses[rng.choice(len(poses), p=p / p.sum())], float)
    elif mode != "upright":
        raise SimulationError(f"unknown resting mode {mode!r}; use 'stable' or 'upright'")
    v = model.vertices @ T[:3, :3].T + T[:3, 3]
    T[2, 3] -= float(v[:, 2].min())
    return T


def _yaw(theta: float) -> NDArray[np.float64]:
    c, s = np.cos(theta), np.sin(theta)
    R = np.eye(4)
    R[:2, :2] = [[c, -s], [s, c]]
    return R


def place_on_table(
    models: Sequence[ObjectModel],
    rng: np.random.Generator,
    *,
    table_center: tuple[float, float],
    table_size: tuple[float, float],
    table_height: float,
    margin: float = 0.05,
    gap: float = 0.02,
    resting: Literal["stable", "upright"] = "stable",
    max_tries: int = 500,
) -> list[NDArray[np.float64]]:
    """Random non-overlapping resting poses ``T_world_object`` (4, 4) on the table top.

    Positions are uniform over the table less ``margin`` [m] at the edges, yaw uniform; the
    objects' footprint circles (about their support centre) stay ``gap`` [m] apart. Raises
    SimulationError when the objects do not fit.
    """
    placed: list[tuple[NDArray[np.float64], float]] = []
    out = []
    for m in models:
        rest = resting_pose(m, rng, resting)
        v = m.vertices @ rest[:3, :3].T + rest[:3, 3]
        centre = 0.5 * (v[:, :2].min(0) + v[:, :2].max(0))
        rest[:2, 3] -= centre  # support centre on the z axis, so yaw turns about it
        radius = float(np.max(np.linalg.norm(v[:, :2] - centre, axis=1)))
        half = np.asarray(table_size, float) / 2 - margin - radius
        if np.any(half < 0):
            raise SimulationError(
                f"object {m.name!r} (footprint radius {radius:.3f} m) does not fit on the "
                f"{table_size[0]} x {table_size[1]} m table with {margin} m margins"
            )
        for _ in range(max_tries):
            xy = np.asarray(table_center, float) + rng.uniform(-half, half)
            if all(np.linalg.norm(xy - c) >= radius + r + gap for c, r in placed):
                break
        else:
            raise SimulationError(
                f"could not place {m.name!r} without overlap after {max_tries} tries; use a "
                "bigger table or fewer objects"
            )
        placed.append((xy, radius))
        T = _yaw(float(rng.uniform(-np.pi, np.pi))) @ rest
        T[:3, 3] += [xy[0], xy[1], table_height + 0.001]
        out.append(T)
    return out
