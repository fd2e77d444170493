"""Straight-line Cartesian paths: pre-grasp -> grasp, lift, retreat, followed by analytic IK.

The hand moves on straight lines in the base frame: position linear, orientation by slerp. At
every step the analytic IK takes the solution nearest the previous step's joints (branch
continuity); a step that would move a joint by more than ``max_joint_step`` is refused (a branch
flip or a singularity on the way), and so is a step whose joint-space midpoint leaves the line by
more than ``max_deviation`` (the straight line must hold between the samples too).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from mobigrasp.config import bounds
from mobigrasp.errors import InvalidArgumentError, PlanningError
from mobigrasp.planning.model import PlanningModel

__all__ = [
    "CartesianConfig",
    "GraspPath",
    "follow_line",
    "line_poses",
    "plan_grasp_path",
    "pregrasp_pose",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CartesianConfig:
    """Straight-line approach, lift and retreat.

    Attributes:
        pregrasp_distance: back-off along the approach axis before the grasp [m].
        lift_height: lift after closing, +z of the base (= world up for an upright base) [m].
        retreat_distance: back-off along -approach after the lift [m] (0: no retreat).
        step: largest translation between IK samples [m].
        angle_step: largest rotation between IK samples [rad].
        max_joint_step: largest joint change between neighbouring samples [rad].
        max_deviation: largest distance [m] of a joint-space midpoint from the straight line.
    """

    pregrasp_distance: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    lift_height: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    retreat_distance: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    step: float = field(default=0.01, metadata=bounds(1e-4, 0.1))
    angle_step: float = field(default=0.05, metadata=bounds(1e-3, 0.5))
    max_joint_step: float = field(default=0.25, metadata=bounds(1e-3, 3.0))
    max_deviation: float = field(default=0.003, metadata=bounds(1e-5, 0.05))


def line_poses(T_start: ArrayLike, T_end: ArrayLike, step: float, angle_step: float) -> FloatArray:
    """Poses (K, 4, 4) from ``T_start`` to ``T_end`` (both included): lerp + slerp.

    K is the smallest count that keeps every step within ``step`` [m] and ``angle_step`` [rad].
    """
    A = np.asarray(T_start, dtype=float)
    B = np.asarray(T_end, dtype=float)
    dist = float(np.linalg.norm(B[:3, 3] - A[:3, 3]))
    rots = Rotation.from_matrix(np.stack([A[:3, :3], B[:3, :3]]))
    angle = float((rots[0].inv() * rots[1]).magnitude())
    k = max(1, int(np.ceil(max(dist / step, angle / angle_step) - 1e-9)))
    s = np.linspace(0.0, 1.0, k + 1)
    out = np.zeros((k + 1, 4, 4))
    out[:, :3, :3] = Slerp([0.0, 1.0], rots)(s).as_matrix()
    out[:, :3, 3] = A[:3, 3] + s[:, None] * (B[:3, 3] - A[:3, 3])
    out[:, 3, 3] = 1.0
    return out


def _deviation(
    model: PlanningModel, qa: FloatArray, qb: FloatArray, Ta: FloatArray, Tb: FloatArray
) -> FloatArray:
    """Distance [m] of the flange at the joint midpoints from the pose midpoints (K-1,)."""
    mid = model.kin.fk((qa + qb) / 2.0)
    return np.linalg.norm(mid[:, :3, 3] - (Ta[:, :3, 3] + Tb[:, :3, 3]) / 2.0, axis=1)


def follow_line(
    model: PlanningModel,
    poses_arm_flange: ArrayLike,
    q_start: ArrayLike,
    config: CartesianConfig | None = None,
    what: str = "path",
) -> FloatArray:
    """Joints (K, 6) [rad] following flange poses (K, 4, 4) in the arm frame from ``q_start``.

    Raises:
        PlanningError: a pose is unreachable, a step flips branch, or the motion between samples
            leaves the line; the message names the step and ``what``.
    """
    cfg = config or CartesianConfig()
    P = np.asarray(poses_arm_flange, dtype=float).reshape(-1, 4, 4)
    q = np.asarray(q_start, dtype=float).reshape(6)
    kin = model.kin
    Q, valid = kin.ik_branches(P, q6_free=q[5])  # all steps at once, then continuity
    out = np.zeros((len(P), 6))
    for i in range(len(P)):
        if not valid[i].any():
            raise PlanningError(
                f"{what}: step {i}/{len(P) - 1}: pose unreachable: {kin.why_unreachable(P[i])}"
            )
        cand = kin.nearest_wrap(Q[i][valid[i]], q)
        cand = cand[~np.any(np.isnan(cand), axis=1)]
        if not len(cand):
            raise PlanningError(
                f"{what}: step {i}/{len(P) - 1}: every IK branch is outside the joint limits"
            )
        best = cand[int(np.argmin(np.linalg.norm(cand - q, axis=1)))]
        step = np.abs(best - q)
        if i and step.max() > cfg.max_joint_step:
            j = int(np.argmax(step))
            raise PlanningError(
                f"{what}: step {i}/{len(P) - 1}: the nearest IK solution moves joint {j + 1} by "
                f"{step[j]:.3f} rad > {cfg.max_joint_step:.3f} rad (branch flip or singularity)"
            )
        q = out[i] = best
    if len(P) > 1:
        dev = _deviation(model, out[:-1], out[1:], P[:-1], P[1:])
        if dev.max() > cfg.max_deviation:
            i = int(np.argmax(dev))
            raise PlanningError(
                f"{what}: between steps {i} and {i + 1} the hand leaves the straight line by "
                f"{dev[i] * 1000:.1f} mm > {cfg.max_deviation * 1000:.1f} mm (near a singularity); "
                "use a smaller CartesianConfig.step or another grasp"
            )
    return out


@dataclass(frozen=True)
class GraspPath:
    """Joint paths of one grasp, all (K_i, 6) [rad]; each segment starts where the last ended.

    Attributes:
        approach: pre-grasp -> grasp (the hand open at ``width_open``).
        lift: grasp -> lifted (the hand closed on the object).
        retreat: lifted -> backed off along -approach (empty when retreat_distance = 0).
        width_open: commanded opening during the approach [m].
        T_base_pregrasp, T_base_grasp: (4, 4) grasp frames at the ends of the approach [m].
    """

    approach: FloatArray
    lift: FloatArray
    retreat: FloatArray
    width_open: float
    T_base_pregrasp: FloatArray
    T_base_grasp: FloatArray

    def __post_init__(self) -> None:
        for name in ("approach", "lift", "retreat"):
            a = np.array(getattr(self, name), dtype=float, copy=True)
            if a.ndim != 2 or a.shape[1] != 6 or len(a) == 0:
                raise InvalidArgumentError(f"GraspPath.{name} must be (K >= 1, 6), got {a.shape}")
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        for name in ("T_base_pregrasp", "T_base_grasp"):
            T = np.array(getattr(self, name), dtype=float, copy=True)
            if T.shape != (4, 4):
                raise InvalidArgumentError(f"GraspPath.{name} must be (4, 4), got {T.shape}")
            T.flags.writeable = False
            object.__setattr__(self, name, T)

    @property
    def q_pregrasp(self) -> FloatArray:
        return self.approach[0]

    @property
    def q_grasp(self) -> FloatArray:
        return self.approach[-1]

    @property
    def segments(self) -> dict[str, FloatArray]:
        return {"approach": self.approach, "lift": self.lift, "retreat": self.retreat}

    @property
    def joint_travel(self) -> float:
        """Sum over joints of |dq| along all segments [rad]."""
        return float(
            sum(np.abs(np.diff(s, axis=0)).sum() for s in self.segments.values() if len(s) > 1)
        )


def pregrasp_pose(T_base_grasp: ArrayLike, distance: float) -> FloatArray:
    """The grasp frame backed off by ``distance`` [m] along its approach axis (-x)."""
    T = np.array(T_base_grasp, dtype=float, copy=True)
    T[:3, 3] -= distance * T[:3, 0]
    return T


def plan_grasp_path(
    model: PlanningModel,
    T_base_grasp: ArrayLike,
    width_open: float,
    width_closed: float,
    q_seed: ArrayLike,
    config: CartesianConfig | None = None,
    *,
    validate: Callable[[FloatArray, float, str], str] | None = None,
    accept: Callable[[GraspPath], str] | None = None,
) -> GraspPath:
    """Pre-grasp -> grasp -> lift -> retreat for one grasp, joints continuous from a pre-grasp.

    The pre-grasp branches are tried nearest ``q_seed`` first; the first branch whose whole path
    holds (and passes ``validate``) wins.

    Args:
        T_base_grasp: (4, 4) [m] grasp frame in the mobile base frame.
        width_open: commanded opening for the approach [m]; sets the TCP depth.
        width_closed: opening once closed on the object [m]; sets the TCP for lift/retreat.
        q_seed: (6,) [rad] the joints the pre-grasp should be nearest (the current ones).
        validate: optional check ``(q (K, 6), width, segment name) -> reason or ""`` (for
            example a collision check) run on every segment.
        accept: optional last check of a whole candidate path ``(path) -> reason or ""``
            (for example that the arm can get to its pre-grasp); a refused branch lets the
            next one be tried.

    Raises:
        PlanningError: no branch gives a valid path; the message holds each branch's reason.
    """
    cfg = config or CartesianConfig()
    G = np.asarray(T_base_grasp, dtype=float).reshape(4, 4)
    pre = pregrasp_pose(G, cfg.pregrasp_distance)
    flange = model.flange_targets(line_poses(pre, G, cfg.step, cfg.angle_step), width_open)
    # after closing, the TCP sits at width_closed: lift and retreat keep the flange where it was
    start_c = model.gripper.closed_frames(G, width_open, width_closed)[0]
    lifted = start_c.copy()
    lifted[2, 3] += cfg.lift_height
    lift_f = model.flange_targets(
        line_poses(start_c, lifted, cfg.step, cfg.angle_step), width_closed
    )
    back = pregrasp_pose(lifted, cfg.retreat_distance)
    ret_f = model.flange_targets(line_poses(lifted, back, cfg.step, cfg.angle_step), width_closed)
    starts = model.kin.ik(flange[0], q_seed=q_seed, all_wraps=False)
    if not len(starts):
        raise PlanningError(f"pre-grasp unreachable: {model.kin.why_unreachable(flange[0])}")
    reasons = []
    for q_pre in starts:
        try:
            approach = follow_line(model, flange, q_pre, cfg, "approach")
            lift = follow_line(model, lift_f, approach[-1], cfg, "lift")
            if cfg.retreat_distance > 0:
                retreat = follow_line(model, ret_f, lift[-1], cfg, "retreat")
            else:
                retreat = lift[-1:].copy()
        except PlanningError as e:
            reasons.append(str(e))
            continue
        why = ""
        if validate is not None:
            for name, seg, w in (
                ("approach", approach, width_open),
                ("lift", lift, width_closed),
                ("retreat", retreat, width_closed),
            ):
                why = validate(seg, w, name)
                if why:
                    break
        if why:
            reasons.append(why)
            continue
        path = GraspPath(approach, lift, retreat, float(width_open), pre, G)
        why = accept(path) if accept is not None else ""
        if why:
            reasons.append(why)
            continue
        return path
    uniq = list(dict.fromkeys(reasons))
    raise PlanningError(
        f"no IK branch of {len(starts)} gives a valid straight-line path: " + "; ".join(uniq[:3])
    )
