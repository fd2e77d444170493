"""Damped least-squares differential IK: for tracking poses online, near the last joints.

The analytic IK (:mod:`.kinematics`) gives seeds and reachability; this tracker corrects the
joints towards a moving target (a drifting object pose, a perturbed arm) with bounded steps.
One step solves ``(J J^T + lambda^2 I) y = e``, ``dq = J^T y`` for the pose error ``e``
(position [m] and rotation vector [rad], base frame: the rows of the geometric Jacobian).
The damping grows only near a singularity (the smallest singular value under ``sigma_min``),
so far from singularities the step is the exact Gauss-Newton step and near them it stays
bounded instead of blowing up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from mobigrasp.config import bounds
from mobigrasp.errors import PlanningError
from mobigrasp.planning.kinematics import ArmKinematics

__all__ = ["DLSConfig", "dls_ik", "dls_step", "pose_error", "track_poses"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DLSConfig:
    """Damped least squares.

    Attributes:
        damping: largest damping lambda [m] (used at a singularity).
        sigma_min: singular value under which damping sets in.
        max_step: largest joint change per step [rad] (the step is scaled down to it).
        max_iters: iterations per target at most.
        tol: convergence threshold on |position error| [m] + |rotation error| [rad].
    """

    damping: float = field(default=0.05, metadata=bounds(0.0, 1.0))
    sigma_min: float = field(default=0.05, metadata=bounds(1e-6, 1.0))
    max_step: float = field(default=0.2, metadata=bounds(1e-4, 3.0))
    max_iters: int = field(default=100, metadata=bounds(1, 10000))
    tol: float = field(default=1e-10, metadata=bounds(0.0, 1.0))


def pose_error(T: ArrayLike, T_target: ArrayLike) -> FloatArray:
    """(6,) error from ``T`` to ``T_target`` (4, 4): position [m], rotation vector [rad]."""
    A = np.asarray(T, dtype=float)
    B = np.asarray(T_target, dtype=float)
    rot = Rotation.from_matrix(B[:3, :3] @ A[:3, :3].T).as_rotvec()
    return np.concatenate([B[:3, 3] - A[:3, 3], rot])


def dls_step(
    kin: ArmKinematics, q: ArrayLike, T_target: ArrayLike, config: DLSConfig | None = None
) -> FloatArray:
    """One damped least-squares joint step (6,) [rad] from ``q`` towards the flange target."""
    cfg = config or DLSConfig()
    q = np.asarray(q, dtype=float).reshape(6)
    e = pose_error(kin.fk(q), T_target)
    J = kin.jacobian(q)
    s_min = float(np.linalg.svd(J, compute_uv=False)[-1])
    lam2 = 0.0 if s_min >= cfg.sigma_min else cfg.damping**2 * (1.0 - (s_min / cfg.sigma_min) ** 2)
    dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), e)
    big = float(np.abs(dq).max())
    if big > cfg.max_step:
        dq *= cfg.max_step / big
    return dq


def dls_ik(
    kin: ArmKinematics, T_target: ArrayLike, q_seed: ArrayLike, config: DLSConfig | None = None
) -> tuple[FloatArray, bool, int]:
    """Iterate DLS steps from ``q_seed`` (6,) to the flange pose ``T_target`` (4, 4).

    Joints are clipped to their limits after each step.

    Returns:
        q (6,) [rad], whether the error fell under ``tol``, and the iterations used.
    """
    cfg = config or DLSConfig()
    q = np.asarray(q_seed, dtype=float).reshape(6).copy()
    for it in range(cfg.max_iters):
        e = pose_error(kin.fk(q), T_target)
        if np.linalg.norm(e[:3]) + np.linalg.norm(e[3:]) < cfg.tol:
            return q, True, it
        q = np.clip(q + dls_step(kin, q, T_target, cfg), kin.q_min, kin.q_max)
    e = pose_error(kin.fk(q), T_target)
    return q, bool(np.linalg.norm(e[:3]) + np.linalg.norm(e[3:]) < cfg.tol), cfg.max_iters


def track_poses(
    kin: ArmKinematics,
    poses: ArrayLike,
    q_start: ArrayLike,
    config: DLSConfig | None = None,
    *,
    max_error: float = 1e-6,
) -> FloatArray:
    """Joints (K, 6) [rad] tracking flange poses (K, 4, 4), each solve warm-started at the last.

    Raises:
        PlanningError: a pose is not reached within ``max_error`` (position [m] + rotation [rad]).
    """
    cfg = config or DLSConfig()
    P = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    q = np.asarray(q_start, dtype=float).reshape(6)
    out = np.zeros((len(P), 6))
    for i, T in enumerate(P):
        q, _, _ = dls_ik(kin, T, q, cfg)
        e = pose_error(kin.fk(q), T)
        err = float(np.linalg.norm(e[:3]) + np.linalg.norm(e[3:]))
        if err > max_error:
            raise PlanningError(
                f"DLS tracking: pose {i}/{len(P) - 1} missed by {err:.2e} "
                f"(> {max_error:.0e}); the target is out of reach or too far "
                "from the last pose"
            )
        out[i] = q
    return out
