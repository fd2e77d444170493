"""The arm's side of a whole-body plan: transfer to the pre-grasp, the timed trajectory, energy.

The transfer is a direct joint move when that is collision-free; otherwise the hand goes
straight up from where it is, across at that height to above the pre-grasp, and straight down
(the heights in ``ArmMotionConfig.via_heights``); when none of these is collision-free,
:func:`plan_transfer` raises PlanningError (grasp choice then tries the next IK branch or
grasp). The grasp's own segments (approach, lift, retreat) come from
:func:`mobigrasp.planning.cartesian.plan_grasp_path`; everything is timed by
:mod:`mobigrasp.planning.timing` and concatenated into one trajectory with named pieces.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mobigrasp.config import bounds
from mobigrasp.errors import PlanningError
from mobigrasp.planning.cartesian import CartesianConfig, follow_line, line_poses
from mobigrasp.planning.collision import CollisionConfig, Scene, check_configurations
from mobigrasp.planning.energy import EnergyModel, arm_energy
from mobigrasp.planning.grasp_choice import GraspChoice
from mobigrasp.planning.model import PlanningModel
from mobigrasp.planning.timing import JointTrajectory, concatenate, time_joint_move, time_path

__all__ = [
    "ArmMotionConfig",
    "arm_motion_energy",
    "arm_trajectory",
    "plan_transfer",
    "transfer_to_pregrasp",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ArmMotionConfig:
    """Arm trajectory settings.

    Attributes:
        dt: sample period [s] (UR's 125 Hz: 0.008 s).
        via_heights: heights [m] above the current hand and the pre-grasp to try for the
            transfer when the direct joint move collides.
        cartesian, collision: as used for the grasp's own path.
    """

    dt: float = field(default=0.008, metadata=bounds(1e-4, 0.1))
    via_heights: tuple[float, ...] = (0.15, 0.30)
    cartesian: CartesianConfig = field(default_factory=CartesianConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)


def plan_transfer(
    model: PlanningModel,
    q0: FloatArray,
    w0: float,
    q_pre: FloatArray,
    T_base_pregrasp: FloatArray,
    width_open: float,
    scene: Scene,
    cfg: ArmMotionConfig,
) -> list[tuple[str, JointTrajectory]]:
    """The arm's move from ``q0`` (6,) [rad] (hand open ``w0`` [m]) to the pre-grasp joints
    ``q_pre`` (6,) [rad] (grasp frame ``T_base_pregrasp`` (4, 4) [m], hand open ``width_open``).

    A direct joint move when it is collision-free, else straight up from the current hand pose,
    a joint move to a point above the pre-grasp and straight down to it (``cfg.via_heights``,
    lowest first). The hand keeps ``w0`` while retracting and opens to ``width_open`` for the
    rest. Every sample of every piece is collision-checked.

    Returns:
        the named timed pieces (``to_pregrasp``, or ``retract``, ``to_via``, ``to_pregrasp``).

    Raises:
        PlanningError: neither the direct move nor any via point is collision-free; the message
            says what the direct move hits.
    """
    kin, w = model.kin, float(width_open)

    def clear(q: FloatArray, width: float = w) -> str:
        ok, why = check_configurations(model, q, width, scene, cfg.collision)
        return "" if ok.all() else why[int(np.argmin(ok))]

    direct = time_joint_move(kin, q0, q_pre, dt=cfg.dt)
    why = clear(direct.q)
    if not why:
        return [("to_pregrasp", direct)]
    G_pre = np.asarray(T_base_pregrasp, dtype=float)
    G_now = model.grasp_frames(q0, w0)
    ccfg = cfg.cartesian
    for h in cfg.via_heights:
        try:
            # straight up from where the hand is, across high, straight down to the pre-grasp
            G_up = G_now.copy()
            G_up[2, 3] += h
            up = follow_line(
                model,
                model.flange_targets(line_poses(G_now, G_up, 0.01, 0.05), w0),
                q0,
                ccfg,
                "retract",
            )
            G_via = G_pre.copy()
            G_via[2, 3] += h
            line = model.flange_targets(line_poses(G_via, G_pre, 0.01, 0.05), w)
            q_via = kin.ik_closest(line[0], q_pre)
            down = follow_line(model, line, q_via, ccfg, "descent")
        except PlanningError:
            continue
        if np.abs(down[-1] - q_pre).max() > 1e-6:
            continue  # the descent ended on another branch than the planned pre-grasp
        move = time_joint_move(kin, up[-1], q_via, dt=cfg.dt)
        if not clear(up, w0) and not clear(move.q) and not clear(down):
            return [
                ("retract", time_path(kin, up, dt=cfg.dt)),
                ("to_via", move),
                ("to_pregrasp", time_path(kin, down, dt=cfg.dt)),
            ]
    heights = ", ".join(f"{h:.2f}" for h in cfg.via_heights)
    raise PlanningError(
        f"the joint move to the pre-grasp collides ({why}) and no via point above the "
        f"pre-grasp ({heights} m) is collision-free"
    )


def transfer_to_pregrasp(
    model: PlanningModel,
    choice: GraspChoice,
    q0: FloatArray,
    w0: float,
    scene: Scene,
    cfg: ArmMotionConfig,
) -> list[tuple[str, JointTrajectory]]:
    """:func:`plan_transfer` to a chosen grasp's pre-grasp (raises PlanningError when none of
    the transfers is collision-free)."""
    return plan_transfer(
        model,
        q0,
        w0,
        choice.path.q_pregrasp,
        choice.path.T_base_pregrasp,
        choice.width_open,
        scene,
        cfg,
    )


def arm_trajectory(
    model: PlanningModel,
    choice: GraspChoice,
    q0: FloatArray,
    w0: float,
    scene: Scene,
    cfg: ArmMotionConfig,
    transfer: list[tuple[str, JointTrajectory]] | None = None,
) -> tuple[JointTrajectory, dict[str, int]]:
    """The whole arm motion for a chosen grasp, timed: transfer, approach, lift, retreat.

    Args:
        transfer: the pieces of an already planned transfer (:func:`plan_transfer`), else it
            is planned here.

    Returns:
        the trajectory, and where each named piece starts in it (sample index).

    Raises:
        PlanningError: no collision-free transfer to the pre-grasp.
    """
    pieces = (
        transfer
        if transfer is not None
        else transfer_to_pregrasp(model, choice, q0, w0, scene, cfg)
    )
    parts = dict(pieces)
    for name, seg in choice.path.segments.items():
        parts[name] = time_path(model.kin, seg, dt=cfg.dt)
    starts, k = {}, 0
    for name, p in parts.items():
        starts[name] = k  # concatenate() drops each later part's first (joining) sample
        k += len(p.times) - 1
    return concatenate(list(parts.values())), starts


def arm_motion_energy(
    model: PlanningModel, arm: JointTrajectory, starts: dict[str, int], em: EnergyModel
) -> float:
    """Gravity work along the arm trajectory; the payload rides from the lift on."""
    k = starts["lift"]
    return arm_energy(model.kin, arm.q[: k + 1], em.gripper_mass) + arm_energy(
        model.kin, arm.q[k:], em.gripper_mass + em.payload
    )
