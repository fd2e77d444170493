"""The physics scene of grasp validation: an object on a small pedestal and a floating RG6.

The object stands in its modelled pose (z up) on a pedestal: a vertical cylinder under its
centre of mass, its top touching the object's underside, 0.2 times as wide as the object's
footprint (4-25 mm radius) so that hands can close around the object's lower part. The object
is under gravity the whole time, so the fingers closing on it push it on a real support. The
hand lifts it off the pedestal, whose contacts are then switched off so the shake can move the
object downwards too.

The hand is a free RG6 (gravity compensated, as an arm's controller compensates it) welded to a
mocap body: moving the mocap body moves the hand through a stiff, slightly compliant weld.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import SimulationError
from mobigrasp.grasping.gripper import ParallelJawGripper
from mobigrasp.objects.model import ObjectModel
from mobigrasp.sim.convex import ConvexConfig
from mobigrasp.sim.objects import add_object_body
from mobigrasp.sim.physics import OBJECT_CONAFFINITY, OBJECT_CONTYPE, ContactSettings, apply_options
from mobigrasp.sim.rg6 import RG6Names, add_rg6

__all__ = ["GraspScene", "build_grasp_scene"]

PEDESTAL_TOP = 0.5  # [m] world height of the pedestal's top face
_PEDESTAL_HEIGHT = 0.3  # [m]


@dataclass(frozen=True)
class GraspScene:
    """A compiled validation scene and the ids a trial needs.

    Attributes:
        model: the compiled model (trials change friction and pedestal contacts in place).
        names: the gripper's element names.
        gripper: the gripper model the hand follows.
        T_world_object: (4, 4) the object's settled resting pose on the pedestal.
        qpos0: the settled state (object at rest), the start of every trial.
        object_body, object_free_qpos: the object's body id and free-joint qpos address.
        object_geoms: (K,) ids of the object's collision geoms.
        base_friction: (K, 3) their nominal friction coefficients.
        pad_geoms: (2,) ids of the left and right pad geoms.
        pedestal_geom: id of the pedestal geom.
        mocap: mocap index of the hand target.
        hand_free_qpos, hand_free_dof: qpos and dof addresses of the hand's free joint.
        actuator: id of the width actuator.
        geom_role: (ngeom,) 1 for object collision geoms, 2 / 3 for the left / right pad, 0 else.
    """

    model: mujoco.MjModel
    names: RG6Names
    gripper: ParallelJawGripper
    T_world_object: NDArray[np.float64]
    qpos0: NDArray[np.float64]
    object_body: int
    object_free_qpos: int
    object_geoms: NDArray[np.int64]
    base_friction: NDArray[np.float64]
    pad_geoms: NDArray[np.int64]
    pedestal_geom: int
    mocap: int
    hand_free_qpos: int
    hand_free_dof: int
    actuator: int
    geom_role: NDArray[np.int64]

    def set_pedestal(self, on: bool, blocks_hand: bool = True) -> None:
        """Switch the pedestal's contacts on or off (model parameters). With ``blocks_hand``
        False it supports the object only and the hand passes through it."""
        if not on:
            contype, conaffinity = 0, 0
        elif blocks_hand:
            contype, conaffinity = OBJECT_CONTYPE, OBJECT_CONAFFINITY
        else:  # collides with the object (contype 1) only, not with the gripper (contype 2)
            contype, conaffinity = 0, 1
        self.model.geom_contype[self.pedestal_geom] = contype
        self.model.geom_conaffinity[self.pedestal_geom] = conaffinity

    def set_friction_scale(self, scale: float) -> None:
        """Scale the object's friction coefficients by ``scale`` (model parameter)."""
        self.model.geom_friction[self.object_geoms] = self.base_friction * float(scale)

    def object_pose(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """(4, 4) current ``T_world_object``."""
        T = np.eye(4)
        T[:3, :3] = data.xmat[self.object_body].reshape(3, 3)
        T[:3, 3] = data.xpos[self.object_body]
        return T

    def pad_contacts(self, data: mujoco.MjData) -> tuple[bool, bool]:
        """Whether the left and the right pad touch the object now."""
        n = data.ncon
        if n == 0:
            return False, False
        role = self.geom_role[np.asarray(data.contact.geom[:n])]  # (n, 2)
        pair = role[:, 0] * role[:, 1]  # object (1) x left pad (2) or right pad (3)
        return bool(np.any(pair == 2)), bool(np.any(pair == 3))

    def hand_object_penetration(self, data: mujoco.MjData) -> float:
        """[m] deepest penetration between a gripper geom and the object or pedestal (>= 0)."""
        n = data.ncon
        if n == 0:
            return 0.0
        g = np.asarray(data.contact.geom[:n])
        body = self.model.geom_bodyid[g]
        hand = self._hand_bodies()
        involved = np.isin(body, hand)
        mixed = involved[:, 0] ^ involved[:, 1]
        if not np.any(mixed):
            return 0.0
        return float(max(0.0, -np.min(np.asarray(data.contact.dist[:n])[mixed])))

    def _hand_bodies(self) -> NDArray[np.int64]:
        base = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, self.names.base)
        root = self.model.body_rootid
        return np.nonzero(root == root[base])[0]


def _pedestal(spec: mujoco.MjSpec, model: ObjectModel) -> tuple[NDArray[np.float64], float]:
    """Add the pedestal; returns T_world_object (object resting on it) and its radius."""
    com = np.asarray(model.physical.center_of_mass, float)
    v = np.asarray(model.vertices, float)
    ext = np.ptp(v[:, :2], axis=0)
    radius = float(np.clip(0.2 * ext.min(), 0.004, 0.025))
    # Height of the object's underside over the pedestal's disc: the highest mesh point below
    # the centre of mass within the disc (or the lowest vertex for a mesh without one there).
    near = np.linalg.norm(v[:, :2] - com[:2], axis=1) <= radius
    below = near & (v[:, 2] < com[2])
    z_contact = float(v[below, 2].max()) if np.any(below) else float(v[:, 2].min())
    lowest = v[:, 2].min()
    if z_contact - lowest > 0.5 * (com[2] - lowest) and np.any(below):
        z_contact = float(lowest)
    T = np.eye(4)
    T[:3, 3] = [-com[0], -com[1], PEDESTAL_TOP - z_contact]
    geom = spec.worldbody.add_geom(
        name="pedestal",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[radius, _PEDESTAL_HEIGHT / 2, 0.0],
        pos=[0.0, 0.0, PEDESTAL_TOP - _PEDESTAL_HEIGHT / 2],
        rgba=[0.5, 0.45, 0.4, 1.0],
    )
    geom.contype, geom.conaffinity = OBJECT_CONTYPE, OBJECT_CONAFFINITY
    return T, radius


def build_grasp_scene(
    model: ObjectModel,
    gripper: ParallelJawGripper,
    *,
    grip_force: float,
    contact: ContactSettings | None = None,
    convex: ConvexConfig | None = None,
    settle_time: float = 0.3,
) -> GraspScene:
    """Compile the scene for ``model`` and let the object settle on the pedestal.

    Raises:
        SimulationError: the object does not stay on the pedestal (falls off while settling).
    """
    spec = mujoco.MjSpec()
    spec.modelname = f"validate_{model.name}"
    spec.compiler.degree = False
    apply_options(spec, contact)
    T_world_object, radius = _pedestal(spec, model)
    add_object_body(spec, model, T_world_object, body_name="object", contact=contact, convex=convex)
    target = spec.worldbody.add_body(name="hand_target", mocap=True, pos=[0, 0, 2.0])
    target.add_site(name="hand_target", size=[0.005] * 3, rgba=[0, 1, 0, 0.3])
    mount = spec.worldbody.add_body(name="hand_mount", pos=[0, 0, 2.0], gravcomp=1.0)
    mount.add_freejoint(name="hand_free")
    names = add_rg6(
        mount, spec, gripper=gripper, grip_force=grip_force, gravcomp=1.0, contact=contact
    ).names
    spec.add_equality(
        name="hand_weld",
        type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1="hand_target",
        name2="hand_mount",
        data=[0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0],
        solref=[0.01, 1.0],
    )
    m = spec.compile()
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    start = data.xpos[body].copy()
    for _ in range(int(settle_time / m.opt.timestep)):
        mujoco.mj_step(m, data)
    moved = float(np.linalg.norm(data.xpos[body] - start))
    if moved > 0.01:
        raise SimulationError(
            f"object {model.name!r} does not rest on the validation pedestal (moved {moved:.3f} m "
            f"while settling on a support of {1000 * radius:.0f} mm radius): it rolls or tips "
            "there, or its centre of mass or mesh is wrong (check that the mesh is watertight)"
        )
    T_settled = np.eye(4)
    T_settled[:3, :3] = data.xmat[body].reshape(3, 3)
    T_settled[:3, 3] = data.xpos[body]
    geoms = np.nonzero((m.geom_bodyid == body) & (m.geom_contype > 0))[0]
    hand_jnt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hand_free")
    pads = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names.pad_geoms]
    role = np.zeros(m.ngeom, dtype=np.int64)
    role[geoms], role[pads[0]], role[pads[1]] = 1, 2, 3
    return GraspScene(
        model=m,
        names=names,
        gripper=gripper,
        T_world_object=T_settled,
        qpos0=np.array(data.qpos),
        object_body=int(body),
        object_free_qpos=int(m.jnt_qposadr[m.body_jntadr[body]]),
        object_geoms=geoms.astype(np.int64),
        base_friction=np.array(m.geom_friction[geoms]),
        pad_geoms=np.array(pads, dtype=np.int64),
        pedestal_geom=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "pedestal"),
        mocap=int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand_target")]),
        hand_free_qpos=int(m.jnt_qposadr[hand_jnt]),
        hand_free_dof=int(m.jnt_dofadr[hand_jnt]),
        actuator=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, names.actuator),
        geom_role=role,
    )
