"""The OnRobot RG6 as a MuJoCo body tree: parallelogram fingers closed by equality constraints.

Frames: the gripper's base body frame is the tool flange, z = approach, x = closing direction
(the "left" finger at +x, the "right" one at -x), y along the fingers' height, exactly as
:meth:`~mobigrasp.grasping.gripper.ParallelJawGripper.T_grasp_flange`. The palm plane lies at
``z = flange_to_palm``.

Each finger is a planar parallelogram (as in MuJoCo Menagerie's Robotiq 2F-85): a *driver* link
hinged on the palm, a *follower* link hinged next to it, both of the linkage length ``L``, and a
*tip* body hinged at the driver's end that carries the pad. An equality ``connect`` joins the
tip to the follower's end, closing the loop, so the tip translates without turning. At driver
angle ``theta`` the pad's inner face sits at ``x = +-(width_offset / 2 + L sin theta)`` and its
middle at ``z = flange_to_palm + L cos theta``: the same width-depth curve as
:func:`mobigrasp.grasping.gripper.rg6`. An equality ``joint`` couples the two drivers (the RG6's
fingers are geared together).

One position actuator opens and closes the hand. It uses a Cartesian *site* transmission from
the left pad's inner-face site relative to the right one's, along x: its length is the opening
width [m] itself, its control the commanded width [m], and its force the grip force [N] between
the pads, clamped to ``[-grip_force, grip_force]`` (set with :func:`set_grip_force`; the RG6
allows 25-120 N). Closing on an object (command below the object's width) therefore squeezes it
with the configured force, independent of the linkage angle, as the RG6 controller does.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import ConfigError, SimulationError
from mobigrasp.grasping.gripper import ParallelJawGripper, rg6
from mobigrasp.sim.physics import (
    GRIPPER_CONAFFINITY,
    GRIPPER_CONTYPE,
    ContactSettings,
    apply_options,
    set_pad_contact,
)

__all__ = [
    "RG6Handles",
    "RG6Names",
    "add_rg6",
    "gripper_width",
    "pad_positions",
    "rg6_spec",
    "set_grip_force",
    "set_opening",
    "set_tcp_width",
]

SIDES = ("left", "right")
_SIGN = {"left": 1.0, "right": -1.0}
# Follower pivot relative to the driver pivot, (x outwards, z): perpendicular to the links at
# mid-stroke, so the parallelogram stays far from its singular (flat) configuration.
_FOLLOWER_DIRECTION = np.deg2rad(124.0)
_FOLLOWER_OFFSET = 0.012  # [m]
# Link axis to the pad's inner face [m]: like the real RG6's, the fingertips reach inwards from
# the linkage, so the links stay out of the region between the pads except near the palm at
# wide openings (the link's inner edge clears the pad's plane up to (_INSET - r) / tan(theta)
# above the pad).
_INSET = 0.030
_LINK_RADIUS = 0.004  # [m]
_MASS_BASE, _MASS_LINK, _MASS_TIP = 1.0, 0.03, 0.05  # [kg]; RG6 total about 1.25 kg
_ARMATURE = 0.005  # [kg m^2] reflected motor inertia on each driver joint


@dataclass(frozen=True)
class RG6Names:
    """Names of the RG6's MuJoCo elements (all carry the prefix given to :func:`add_rg6`).

    Attributes:
        prefix: the common name prefix.
        base: the hand body (frame = tool flange).
        flange_site: site at the flange (the base body origin).
        tcp_site: site at the grasp centre for the width set by :func:`set_tcp_width`.
        actuator: the width actuator (control and length in metres, force in newtons).
        drivers, followers, tips: (left, right) joint names of each link.
        tip_bodies: (left, right) fingertip bodies.
        pad_geoms: (left, right) pad collision geoms.
        pad_sites: (left, right) sites at the middle of the pads' inner faces.
        loops: (left, right) ``connect`` equalities closing the parallelograms.
        coupling: ``joint`` equality that makes the right driver follow the left one.
    """

    prefix: str
    base: str
    flange_site: str
    tcp_site: str
    actuator: str
    drivers: tuple[str, str]
    followers: tuple[str, str]
    tips: tuple[str, str]
    tip_bodies: tuple[str, str]
    pad_geoms: tuple[str, str]
    pad_sites: tuple[str, str]
    loops: tuple[str, str]
    coupling: str

    @classmethod
    def with_prefix(cls, prefix: str) -> RG6Names:
        p = prefix

        def pair(kind: str) -> tuple[str, str]:
            return (f"{p}left_{kind}", f"{p}right_{kind}")

        return cls(
            prefix=p,
            base=f"{p}base",
            flange_site=f"{p}flange",
            tcp_site=f"{p}tcp",
            actuator=f"{p}width",
            drivers=pair("driver"),
            followers=pair("follower"),
            tips=pair("tip"),
            tip_bodies=pair("tip_body"),
            pad_geoms=pair("pad"),
            pad_sites=pair("pad_site"),
            loops=pair("loop"),
            coupling=f"{p}coupling",
        )


@dataclass(frozen=True)
class RG6Handles:
    """What :func:`add_rg6` built: the names, the base body and the gripper model it follows."""

    names: RG6Names
    base: mujoco.MjsBody
    gripper: ParallelJawGripper


def _check_linkage(gripper: ParallelJawGripper) -> None:
    if gripper.link_length <= 0.0:
        raise ConfigError(
            f"gripper {gripper.name!r} has no linkage (link_length = 0); the MuJoCo RG6 needs a "
            "parallelogram gripper such as mobigrasp.grasping.gripper.rg6()"
        )


def _angle_range(gripper: ParallelJawGripper) -> tuple[float, float]:
    return (
        float(gripper.finger_angle(gripper.min_width)),
        float(gripper.finger_angle(gripper.max_width)),
    )


def add_rg6(
    parent: mujoco.MjsBody,
    spec: mujoco.MjSpec,
    *,
    prefix: str = "rg6/",
    gripper: ParallelJawGripper | None = None,
    grip_force: float | None = None,
    gravcomp: float = 0.0,
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
    contact: ContactSettings | None = None,
) -> RG6Handles:
    """Add an RG6 under ``parent``; its base frame (the flange) at ``pos``/``quat`` in ``parent``.

    Args:
        parent: body to attach to (a robot's last link, the world, or a free mount body).
        spec: the spec that owns ``parent`` (equalities and the actuator are added to it).
        prefix: prefix of every element name (see :class:`RG6Names`).
        gripper: the linkage model to follow (default :func:`~mobigrasp.grasping.gripper.rg6`).
        grip_force: force limit [N] between the pads (default ``gripper.max_force``).
        gravcomp: gravity compensation of the gripper's bodies (1 for a floating hand).
        pos, quat: pose of the flange in ``parent`` (quaternion w, x, y, z).
        contact: pad contact parameters (default :class:`ContactSettings`).

    Returns:
        The names and the base body. The gripper starts (qpos0) at theta = 0, width
        ``gripper.width_offset``; use :func:`set_opening` to start elsewhere.
    """
    g = gripper or rg6()
    _check_linkage(g)
    force = g.max_force if grip_force is None else float(grip_force)
    _check_force(g, force)
    names = RG6Names.with_prefix(prefix)
    L, t = g.link_length, g.finger_thickness
    z0 = g.flange_to_palm
    lo, hi = _angle_range(g)
    if spec.compiler.degree:  # joint ranges are read in the spec's angle unit
        lo, hi = float(np.rad2deg(lo)), float(np.rad2deg(hi))

    base = parent.add_body(name=names.base, pos=list(pos), quat=list(quat), gravcomp=gravcomp)
    px, py, pz = g.palm_size  # grasp-frame (x approach, y closing, z height) sizes
    hand = base.add_geom(
        name=f"{prefix}hand",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[py / 2, pz / 2, px / 2],
        pos=[0.0, 0.0, z0 - px / 2],
        mass=_MASS_BASE,
        rgba=[0.55, 0.57, 0.6, 1.0],
    )
    hand.contype, hand.conaffinity = GRIPPER_CONTYPE, GRIPPER_CONAFFINITY
    base.add_site(name=names.flange_site, size=[0.005, 0.005, 0.005])
    base.add_site(
        name=names.tcp_site,
        pos=[0.0, 0.0, float(g.tcp_depth(g.max_width))],
        size=[0.004, 0.004, 0.004],
        rgba=[1.0, 0.2, 0.2, 1.0],
    )

    inset = _INSET
    pivot_x = g.width_offset / 2.0 + inset
    fx = _FOLLOWER_OFFSET * np.sin(_FOLLOWER_DIRECTION)
    fz = _FOLLOWER_OFFSET * np.cos(_FOLLOWER_DIRECTION)
    for i, side in enumerate(SIDES):
        s = _SIGN[side]
        axis = [0.0, s, 0.0]  # positive angle opens the finger on both sides
        driver = base.add_body(
            name=f"{prefix}{side}_driver_body", pos=[s * pivot_x, 0.0, z0], gravcomp=gravcomp
        )
        driver.add_joint(
            name=names.drivers[i],
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=axis,
            range=[lo, hi],
            armature=_ARMATURE,
            damping=0.05,
        )
        _link_geom(driver, f"{prefix}{side}_driver_link", L)
        tip = driver.add_body(name=names.tip_bodies[i], pos=[0.0, 0.0, L], gravcomp=gravcomp)
        tip.add_joint(
            name=names.tips[i],
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=axis,
            damping=0.01,
            armature=1e-4,
        )
        pad = tip.add_geom(
            name=names.pad_geoms[i],
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[t / 2, g.finger_height / 2, g.pad_length / 2],
            pos=[-s * (inset - t / 2), 0.0, 0.0],
            mass=_MASS_TIP / 2,
            rgba=[0.15, 0.15, 0.15, 1.0],
        )
        set_pad_contact(pad, contact)
        bracket = tip.add_geom(  # joins the pad's back to the links' ends
            name=f"{prefix}{side}_bracket",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(inset - t) / 2, g.finger_height / 2, 0.004],
            pos=[-s * (inset - t) / 2, 0.0, 0.0],
            mass=_MASS_TIP / 2,
            rgba=[0.8, 0.8, 0.82, 1.0],
        )
        bracket.contype, bracket.conaffinity = GRIPPER_CONTYPE, GRIPPER_CONAFFINITY
        tip.add_site(name=names.pad_sites[i], pos=[-s * inset, 0.0, 0.0], size=[0.003] * 3)
        follower = base.add_body(
            name=f"{prefix}{side}_follower_body",
            pos=[s * (pivot_x + fx), 0.0, z0 + fz],
            gravcomp=gravcomp,
        )
        follower.add_joint(
            name=names.followers[i],
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=axis,
            damping=0.01,
            armature=1e-4,
        )
        _link_geom(follower, f"{prefix}{side}_follower_link", L)
        spec.add_equality(
            name=names.loops[i],
            type=mujoco.mjtEq.mjEQ_CONNECT,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=names.tip_bodies[i],
            name2=f"{prefix}{side}_follower_body",
            data=[s * fx, 0.0, fz] + [0.0] * 9,
            solref=[0.004, 1.0],
        )
    spec.add_equality(
        name=names.coupling,
        type=mujoco.mjtEq.mjEQ_JOINT,
        objtype=mujoco.mjtObj.mjOBJ_JOINT,
        name1=names.drivers[1],
        name2=names.drivers[0],
        data=[0.0, 1.0] + [0.0] * 10,
        solref=[0.004, 1.0],
    )
    act = spec.add_actuator(
        name=names.actuator,
        trntype=mujoco.mjtTrn.mjTRN_SITE,
        target=names.pad_sites[0],
        refsite=names.pad_sites[1],
        gear=[1.0, 0, 0, 0, 0, 0],
        ctrlrange=[g.min_width, g.max_width],
        ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        forcerange=[-force, force],
        forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )
    # Saturates at the grip force once the command is 5 mm below the object's width.
    act.set_to_position(kp=g.max_force / 0.005, dampratio=1.0)
    return RG6Handles(names=names, base=base, gripper=g)


def _link_geom(body: mujoco.MjsBody, name: str, length: float) -> None:
    geom = body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0.0, 0.0, 0.0, 0.0, 0.0, length],
        size=[_LINK_RADIUS, 0, 0],
        mass=_MASS_LINK,
        rgba=[0.8, 0.8, 0.82, 1.0],
    )
    geom.contype, geom.conaffinity = GRIPPER_CONTYPE, GRIPPER_CONAFFINITY


def _check_force(gripper: ParallelJawGripper, force: float) -> None:
    if not (gripper.min_force <= force <= gripper.max_force):
        raise ConfigError(
            f"grip force {force} N is outside the {gripper.name} range "
            f"[{gripper.min_force}, {gripper.max_force}] N"
        )


def rg6_spec(
    free: bool = True,
    *,
    gripper: ParallelJawGripper | None = None,
    grip_force: float | None = None,
    contact: ContactSettings | None = None,
    prefix: str = "rg6/",
) -> tuple[mujoco.MjSpec, RG6Names]:
    """A spec holding one RG6: on a free joint (``free``, gravity-compensated) or fixed to the
    world with the flange at the origin, z = approach pointing down (-z world).

    Returns:
        The spec (physics options from :class:`ContactSettings`) and the gripper's names.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "rg6"
    apply_options(spec, contact)
    # flange z (approach) pointing down: rotate 180 deg about x
    quat = (0.0, 1.0, 0.0, 0.0)
    if free:
        mount = spec.worldbody.add_body(name=f"{prefix}mount", quat=list(quat), gravcomp=1.0)
        mount.add_freejoint(name=f"{prefix}free")
        handles = add_rg6(
            mount,
            spec,
            prefix=prefix,
            gripper=gripper,
            grip_force=grip_force,
            gravcomp=1.0,
            contact=contact,
        )
    else:
        handles = add_rg6(
            spec.worldbody,
            spec,
            prefix=prefix,
            gripper=gripper,
            grip_force=grip_force,
            quat=quat,
            contact=contact,
        )
    return spec, handles.names


# --- run-time helpers on a compiled model ---------------------------------------------------
def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise SimulationError(
            f"the model has no {obj.name[6:].lower()} named {name!r}; was the "
            "RG6 added with the same prefix?"
        )
    return int(i)


def set_grip_force(
    model: mujoco.MjModel,
    names: RG6Names,
    force: float,
    gripper: ParallelJawGripper | None = None,
) -> None:
    """Set the grip force limit [N] (RG6: 25-120 N) of a compiled model, in place."""
    g = gripper or rg6()
    _check_force(g, float(force))
    a = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, names.actuator)
    model.actuator_forcerange[a] = (-float(force), float(force))


def set_tcp_width(
    model: mujoco.MjModel,
    names: RG6Names,
    width: float,
    gripper: ParallelJawGripper | None = None,
) -> None:
    """Move the TCP site to the grasp centre at opening ``width`` [m] (model parameter)."""
    g = gripper or rg6()
    s = _id(model, mujoco.mjtObj.mjOBJ_SITE, names.tcp_site)
    model.site_pos[s] = (0.0, 0.0, float(g.tcp_depth(width)))


def set_opening(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    names: RG6Names,
    width: float,
    gripper: ParallelJawGripper | None = None,
) -> None:
    """Put the fingers at opening ``width`` [m] (all loop joints consistent), command it, and
    recompute the kinematics. Velocities of the finger joints are zeroed."""
    g = gripper or rg6()
    theta = float(g.finger_angle(width))
    for joint, value in (
        *((j, theta) for j in names.drivers),
        *((j, theta) for j in names.followers),
        *((j, -theta) for j in names.tips),
    ):
        jid = _id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        data.qpos[model.jnt_qposadr[jid]] = value
        data.qvel[model.jnt_dofadr[jid]] = 0.0
    data.ctrl[_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, names.actuator)] = float(width)
    mujoco.mj_forward(model, data)


def pad_positions(
    model: mujoco.MjModel, data: mujoco.MjData, names: RG6Names
) -> NDArray[np.float64]:
    """(2, 3) [m] world positions of the left and right pad inner-face sites."""
    ids = [_id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in names.pad_sites]
    return np.array(data.site_xpos[ids], dtype=float)


def gripper_width(model: mujoco.MjModel, data: mujoco.MjData, names: RG6Names) -> float:
    """The measured opening [m]: distance between the pads' inner faces along closing (x)."""
    a = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, names.actuator)
    return float(data.actuator_length[a])
