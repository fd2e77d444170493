"""Energy estimates [J] for plans: a rough, documented model, meant for comparing plans.

Base (mechanical work at the wheels, no regeneration):

- drive d [m] with peak speed v: ``m g c_rr |d| + m v^2 / 2`` (rolling resistance, plus the
  kinetic energy spent accelerating and lost braking);
- turn on the spot by psi [rad] with peak yaw rate w: ``m g c_rr (track / 2) |psi| + I w^2 / 2``
  with ``I = m (L^2 + W^2) / 12`` (a uniform plate over the footprint).

Arm: the work against gravity, counted in both directions (no regeneration):
``sum_t sum_j |tau_j(q_t) (q_{t+1, j} - q_{t, j})|``, with the gravity torques tau from the link
masses placed at the middle of each link's DH segment and the gripper (plus any payload) at the
TCP. Friction and the arm's inertia are left out: at UR speeds gravity dominates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds
from mobigrasp.planning.base_path import BasePath
from mobigrasp.planning.kinematics import ArmKinematics

__all__ = ["EnergyModel", "arm_energy", "base_energy", "gravity_torques"]

G = 9.81
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EnergyModel:
    """Parameters of the energy estimate (see the module docstring).

    Attributes:
        rolling_resistance: rolling resistance coefficient c_rr of the base's wheels.
        wheel_track: distance between the drive wheels [m] (an estimate for the MiR200).
        gripper_mass: mass at the TCP [kg] (RG6: 1.25 kg).
        payload: object mass carried [kg] (counted from the grasp on, when given).
    """

    rolling_resistance: float = field(default=0.02, metadata=bounds(0.0, 0.5))
    wheel_track: float = field(default=0.45, metadata=bounds(0.05, 2.0))
    gripper_mass: float = field(default=1.25, metadata=bounds(0.0, 20.0))
    payload: float = field(default=0.0, metadata=bounds(0.0, 20.0))


def gravity_torques(
    kin: ArmKinematics, q: ArrayLike, tcp_mass: float = 0.0, tcp_offset: float = 0.2
) -> FloatArray:
    """Joint torques (T, 6) [N m] that hold the arm against gravity at joints ``q`` (T, 6).

    The arm base must be upright (gravity along -z of the arm base frame). Link masses sit at
    the middle of their DH segments; ``tcp_mass`` [kg] sits ``tcp_offset`` [m] along flange z.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    F = kin.link_frames(q)  # (T, 7, 4, 4)
    p = F[:, :6, :3, 3]  # joint j sits at frame j-1
    z = F[:, :6, :3, 2]
    origins = F[:, :, :3, 3]
    com = (origins[:, :-1] + origins[:, 1:]) / 2.0  # (T, 6, 3): link i between frames i-1, i
    masses = np.asarray(kin.link_masses, dtype=float)
    tcp = F[:, 6, :3, 3] + tcp_offset * F[:, 6, :3, 2]
    com = np.concatenate([com, tcp[:, None]], axis=1)  # (T, 7, 3)
    masses = np.concatenate([masses, [tcp_mass]])
    link_of = np.array([0, 1, 2, 3, 4, 5, 5])  # the TCP mass rides on link 6
    # Jv[t, i, j] = z_j x (c_i - p_j); only joints j <= link(i) move mass i
    lever = com[:, :, None, :] - p[:, None, :, :]  # (T, 7, 6, 3)
    Jv_z = np.cross(z[:, None, :, :], lever)[..., 2]  # z component (T, 7, 6)
    mask = np.arange(6)[None, :] <= link_of[:, None]  # (7, 6)
    return np.einsum("i,tij,ij->tj", masses * G, Jv_z, mask)


def arm_energy(kin: ArmKinematics, q: ArrayLike, tcp_mass: float = 1.25) -> float:
    """Work [J] against gravity along a joint trajectory ``q`` (T, 6) [rad], both directions."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    if len(q) < 2:
        return 0.0
    mid = (q[:-1] + q[1:]) / 2.0
    tau = gravity_torques(kin, mid, tcp_mass=tcp_mass)
    return float(np.abs(tau * np.diff(q, axis=0)).sum())


def base_energy(
    path: BasePath,
    mass: float,
    model: EnergyModel | None = None,
    footprint: tuple[float, float] = (0.90, 0.58),
) -> float:
    """Work [J] at the wheels for a base path, for a robot of ``mass`` [kg]."""
    m = model or EnergyModel()
    L, W = footprint
    inertia = mass * (L**2 + W**2) / 12.0
    e = 0.0
    for s in path.segments:
        if s.kind == "drive":
            e += mass * G * m.rolling_resistance * abs(s.amount) + 0.5 * mass * s.peak**2
        else:
            e += (
                mass * G * m.rolling_resistance * m.wheel_track / 2.0 * abs(s.amount)
                + 0.5 * inertia * s.peak**2
            )
    return float(e)
