"""Choose one grasp: reachable, collision-free, cheap to reach; and say why.

Rules (``GraspChoiceConfig.rule``):

- ``closest`` (the thesis' rule): the grasp whose centre is nearest the current gripper centre.
- ``cost`` (default): the cheapest by
  ``w_base * base_distance + w_arm * arm_motion + w_quality * (1 - quality)
  + w_sim * (1 - sim_success)``, with ``sim_success`` NaN (not validated) counted as
  ``sim_unknown``. ``arm_motion`` is the weighted joint distance [rad] from the current joints
  to the pre-grasp solution nearest them.

Both rules keep only grasps that pass every check, cheapest first, stopping at the first that
passes: the approach must not point up (approach z <= ``max_approach_z``), the opening
``width + width_clearance`` must fit the stroke, grasp and pre-grasp must have IK solutions, the
hand at the grasp must not collide, open or closed (closing moves the RG6's fingertips forward
with the flange held), and the straight-line approach, lift and retreat must be
followed by IK without a branch flip and without the hand or arm colliding at any step. (The
thesis took the closest grasp unchecked; checking is the only difference under ``closest``.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds, choices
from mobigrasp.errors import PlanningError
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.planning.cartesian import CartesianConfig, GraspPath, plan_grasp_path
from mobigrasp.planning.collision import (
    CollisionConfig,
    Scene,
    check_configurations,
    check_hand_poses,
)
from mobigrasp.planning.model import PlanningModel

__all__ = ["GraspChoice", "GraspChoiceConfig", "GraspRecord", "choose_grasp", "explain_lines"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GraspChoiceConfig:
    """How a grasp is chosen (see the module docstring for the cost).

    Attributes:
        rule: ``cost`` (default) or ``closest`` (the thesis' rule).
        max_approach_z: largest z component of the approach direction (base frame); 0.25 lets
            the approach tilt about 14 degrees upwards from horizontal at most.
        width_clearance: opening beyond the object's width for the approach [m].
        w_base: cost per metre of base travel (well above the arm's: moving the base is slow).
        w_arm: cost per weighted radian of arm motion.
        joint_weights: (6,) weights of the joints in the arm motion (heavy joints count more).
        w_quality, w_sim: weights of (1 - quality) and (1 - sim_success).
        sim_unknown: sim_success assumed where it is NaN (not validated).
        max_path_checks: how many grasps (cheapest first) get the full path check at most.
    """

    rule: Literal["cost", "closest"] = field(default="cost", metadata=choices("cost", "closest"))
    max_approach_z: float = field(default=0.25, metadata=bounds(-1.0, 1.0))
    width_clearance: float = field(default=0.01, metadata=bounds(0.0, 0.1))
    w_base: float = field(default=10.0, metadata=bounds(0.0, None))
    w_arm: float = field(default=1.0, metadata=bounds(0.0, None))
    joint_weights: tuple[float, ...] = (1.0, 1.0, 0.8, 0.5, 0.5, 0.3)
    w_quality: float = field(default=1.0, metadata=bounds(0.0, None))
    w_sim: float = field(default=2.0, metadata=bounds(0.0, None))
    sim_unknown: float = field(default=0.5, metadata=bounds(0.0, 1.0))
    max_path_checks: int = field(default=40, metadata=bounds(1, 100000))
    cartesian: CartesianConfig = field(default_factory=CartesianConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)


@dataclass(frozen=True)
class GraspRecord:
    """Why one grasp won or lost.

    Attributes:
        index: row in the input GraspSet.
        accepted: True only for the chosen grasp.
        reason: "chosen", the first check it failed, or why it was not checked.
        stage: how far it got: ``filter``, ``ik``, ``collision``, ``path``, ``unchecked``,
            ``chosen``.
        terms: cost terms (``base``, ``arm``, ``quality``, ``sim``, ``distance``) where known.
        cost: the ranking value (cost, or centre distance [m] for ``closest``); inf if unknown.
    """

    index: int
    accepted: bool
    reason: str
    stage: str
    terms: dict[str, float]
    cost: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "accepted": self.accepted,
            "reason": self.reason,
            "stage": self.stage,
            "cost": self.cost,
            **self.terms,
        }


@dataclass(frozen=True)
class GraspChoice:
    """The chosen grasp and its joint paths, with every grasp's record.

    Attributes:
        index: row of the chosen grasp in the input GraspSet.
        T_base_grasp: (4, 4) [m] its grasp frame in the base frame.
        width: object width [m]; width_open: commanded opening for the approach [m].
        path: pre-grasp -> grasp -> lift -> retreat joints.
        cost: its ranking value; terms: its cost terms.
        rule: the rule used.
        records: one GraspRecord per input grasp, best first.
    """

    index: int
    T_base_grasp: FloatArray
    width: float
    width_open: float
    path: GraspPath
    cost: float
    terms: dict[str, float]
    rule: str
    records: tuple[GraspRecord, ...]


def _arm_distance(
    model: PlanningModel, T_arm_flange: FloatArray, q_current: FloatArray, weights: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Weighted joint distance (N,) to the nearest IK solution of each pose, and that solution."""
    Q, valid = model.kin.ik_branches(T_arm_flange, q6_free=q_current[5])
    Qn = model.kin.nearest_wrap(np.where(valid[..., None], Q, 0.0), q_current)
    d = np.sqrt((((Qn - q_current) ** 2) * weights).sum(axis=-1))
    d = np.where(valid & ~np.isnan(d), d, np.inf)
    best = np.argmin(d, axis=1)
    return d[np.arange(len(d)), best], Qn[np.arange(len(d)), best]


def choose_grasp(
    grasps: GraspSet,
    model: PlanningModel,
    q_current: ArrayLike,
    scene: Scene,
    *,
    width_current: float | None = None,
    config: GraspChoiceConfig | None = None,
    base_distance: float = 0.0,
    accept_path: Callable[[GraspPath], str] | None = None,
) -> GraspChoice:
    """Choose one grasp of ``grasps`` (frame ``base``) for the arm at ``q_current`` (6,) [rad].

    Args:
        scene: table, other objects' clouds and robot body in the ``base`` frame.
        width_current: current gripper opening [m] (sets the current gripper centre); default
            the gripper's largest opening.
        base_distance: base travel [m] already needed to get here (base placement), costed
            with ``w_base``.
        accept_path: optional last check of each candidate's path (IK branch), ``(path) ->
            reason or ""``, e.g. that the arm has a collision-free transfer to its pre-grasp;
            a refused branch lets the next branch, then the next grasp, be tried.

    Raises:
        PlanningError: no grasp passes every check; the message lists the best rejected ones
            and their reasons, and a count per reason.
    """
    cfg = config or GraspChoiceConfig()
    if grasps.frame != "base":
        raise PlanningError(
            f"grasp choice needs grasps in the robot base frame 'base', got "
            f"'{grasps.frame}'; move them with GraspSet.transformed(T_base_...)"
        )
    if scene.frame != "base":
        raise PlanningError(f"grasp choice needs the scene in frame 'base', got '{scene.frame}'")
    if len(grasps) == 0:
        raise PlanningError("no grasps to choose from")
    q0 = np.asarray(q_current, dtype=float).reshape(6)
    g = model.gripper
    wcur = g.max_width if width_current is None else float(width_current)
    weights = np.asarray(cfg.joint_weights, dtype=float)
    n = len(grasps)
    G = np.asarray(grasps.poses)
    reasons = [""] * n
    stage = ["filter"] * n

    def reject(mask: NDArray[np.bool_], why: list[str] | str, st: str) -> None:
        for i in np.nonzero(mask)[0]:
            if not reasons[i]:
                reasons[i] = why if isinstance(why, str) else why[i]
                stage[i] = st

    az = grasps.approaches[:, 2]
    reject(
        az > cfg.max_approach_z,
        [f"approaches from below (approach z = {a:+.2f} > {cfg.max_approach_z})" for a in az],
        "filter",
    )
    w_open = grasps.widths + cfg.width_clearance
    reject(
        w_open > g.max_width + 1e-12,
        [
            f"opening {w:.3f} m (width + clearance) exceeds the {g.max_width:.3f} m stroke"
            for w in w_open
        ],
        "filter",
    )
    w_open = np.clip(w_open, g.min_width, g.max_width)
    # IK of grasp and pre-grasp, batched
    pre = G.copy()
    pre[:, :3, 3] -= cfg.cartesian.pregrasp_distance * G[:, :3, 0]
    d_pre, _ = _arm_distance(model, model.flange_targets(pre, w_open), q0, weights)
    d_grasp, _ = _arm_distance(model, model.flange_targets(G, w_open), q0, weights)
    reject(~np.isfinite(d_grasp), "grasp pose unreachable (no IK solution within the limits)", "ik")
    reject(
        ~np.isfinite(d_pre), "pre-grasp pose unreachable (no IK solution within the limits)", "ik"
    )
    # the hand at the grasp
    alive = np.array([r == "" for r in reasons])
    if alive.any():
        idx = np.nonzero(alive)[0]
        _, why = check_hand_poses(model, G[idx], w_open[idx], scene, cfg.collision)
        full = [""] * n
        for i, r in zip(idx, why):
            full[i] = r and f"at the grasp: {r}"
        reject(np.array([bool(r) for r in full]), full, "collision")
    # the hand closed on the object: the flange stays, the RG6's fingertips move forward
    alive = np.array([r == "" for r in reasons])
    if alive.any():
        idx = np.nonzero(alive)[0]
        closed = np.clip(grasps.widths[idx], g.min_width, g.max_width)
        G_closed = g.closed_frames(G[idx], w_open[idx], closed)
        _, why = check_hand_poses(model, G_closed, closed, scene, cfg.collision)
        full = [""] * n
        for i, r in zip(idx, why):
            full[i] = r and f"closed at the grasp: {r}"
        reject(np.array([bool(r) for r in full]), full, "collision")
    # cost terms
    centre = model.grasp_frames(q0, wcur)[:3, 3]
    dist = np.linalg.norm(grasps.centers - centre, axis=1)
    sim = np.where(np.isnan(grasps.sim_success), cfg.sim_unknown, grasps.sim_success)
    t_base = np.full(n, cfg.w_base * base_distance)
    t_arm = cfg.w_arm * d_pre
    t_q = cfg.w_quality * (1.0 - grasps.quality)
    t_sim = cfg.w_sim * (1.0 - sim)
    total = t_base + t_arm + t_q + t_sim
    rank_value = dist if cfg.rule == "closest" else total
    terms = [
        {
            "base": float(t_base[i]),
            "arm": float(t_arm[i]),
            "quality": float(t_q[i]),
            "sim": float(t_sim[i]),
            "distance": float(dist[i]),
            "total": float(total[i]),
        }
        for i in range(n)
    ]
    # full path checks, cheapest first
    order = [i for i in np.argsort(rank_value, kind="stable") if not reasons[i]]
    chosen: int | None = None
    path: GraspPath | None = None

    def validate(q: FloatArray, width: float, name: str) -> str:
        ok, why = check_configurations(model, q, width, scene, cfg.collision)
        if ok.all():
            return ""
        k = int(np.argmin(ok))
        return f"{name} step {k}/{len(q) - 1}: {why[k]}"

    checked = 0
    for i in order:
        if chosen is not None:
            reasons[i], stage[i] = "feasible so far, but ranked below the chosen grasp", "unchecked"
            continue
        if checked >= cfg.max_path_checks:
            reasons[i], stage[i] = (
                f"not path-checked (max_path_checks = {cfg.max_path_checks} reached)",
                "unchecked",
            )
            continue
        checked += 1
        w_closed = float(np.clip(grasps.widths[i], g.min_width, g.max_width))
        try:
            path = plan_grasp_path(
                model,
                G[i],
                float(w_open[i]),
                w_closed,
                q0,
                cfg.cartesian,
                validate=validate,
                accept=accept_path,
            )
        except PlanningError as e:
            reasons[i], stage[i] = str(e), "path"
            continue
        chosen = int(i)
        reasons[i], stage[i] = "chosen", "chosen"
    records = [
        GraspRecord(
            i,
            i == chosen,
            reasons[i],
            stage[i],
            terms[i],
            float(rank_value[i]) if np.isfinite(rank_value[i]) else float("inf"),
        )
        for i in range(n)
    ]
    stage_rank = {"chosen": 0, "unchecked": 1, "path": 2, "collision": 3, "ik": 4, "filter": 5}
    records.sort(key=lambda r: (stage_rank[r.stage], r.cost))
    if chosen is None or path is None:
        raise PlanningError(_no_grasp_message(records, n))
    return GraspChoice(
        index=chosen,
        T_base_grasp=G[chosen].copy(),
        width=float(grasps.widths[chosen]),
        width_open=float(w_open[chosen]),
        path=path,
        cost=float(rank_value[chosen]),
        terms=terms[chosen],
        rule=cfg.rule,
        records=tuple(records),
    )


def _no_grasp_message(records: list[GraspRecord], n: int) -> str:
    counts: dict[str, int] = {}
    for r in records:
        key = r.reason.split(":")[0] if r.stage == "path" else r.reason.split(" (")[0]
        counts[key] = counts.get(key, 0) + 1
    summary = "; ".join(f"{c} x {k}" for k, c in sorted(counts.items(), key=lambda kv: -kv[1]))
    best = "; ".join(f"#{r.index} ({r.stage}): {r.reason}" for r in records[:3])
    return (
        f"no feasible grasp among {n}: {summary}. Best rejected: {best}. Move the base "
        "(base placement), or generate grasps that approach from the side or above"
    )


def explain_lines(records: tuple[GraspRecord, ...] | list[GraspRecord], top: int = 5) -> list[str]:
    """Human-readable lines: the chosen grasp, the best grasps ranked below it, and the ``top``
    cheapest grasps rejected by a check (reach, collision, table, stroke), with cost terms."""
    chosen = [r for r in records if r.accepted]
    ranked_below = [r for r in records if not r.accepted and r.stage == "unchecked"]
    failed = [r for r in records if not r.accepted and r.stage != "unchecked"]
    lines = []
    for r in chosen + ranked_below[: min(2, top)] + failed[:top]:
        t = r.terms
        terms = (
            f"base {t['base']:.2f} + arm {t['arm']:.2f} + quality {t['quality']:.2f} + "
            f"sim {t['sim']:.2f} = {t['total']:.2f}; centre distance {t['distance']:.3f} m"
        )
        tag = "CHOSEN " if r.accepted else "rejected"
        lines.append(f"{tag} #{r.index:<4d} [{r.stage}] {terms} -- {r.reason}")
    return lines
