"""What a simulated motion cost and whether the base kept its limits: :class:`MotionMeter`.

Hooked into :attr:`SimWorld.step_hooks`, the meter integrates over every physics step (2 ms):

- **arm energy** [J]: the positive mechanical work of the six joint motors,
  ``sum_t dt sum_j max(0, tau_j qd_j)``, with ``tau_j`` the joint's motor torque: the PD
  actuator's force plus the gravity compensation MuJoCo applies to the links (the UR
  controller's gravity compensation is the motor's work too). Work done by gravity on a
  lowering arm is not recovered (no regeneration), so braking costs nothing and lifting costs
  its potential energy;
- **base energy** [J]: the positive mechanical work of the base's planar actuators (what
  accelerates the robot's 77 kg + arm; braking is not recovered) plus rolling resistance, which
  the simulated base does not have: ``m g c_rr`` per metre driven and ``m g c_rr track / 2``
  per radian turned, with the coefficients of :class:`mobigrasp.planning.EnergyModel`
  (c_rr 0.02, track 0.45 m), ``m`` the whole robot;
- **base travel**: the distance [m] and angle [rad] the base really moved;
- **base limits**: every ``sample_steps`` steps (20 ms) the forward speed, yaw rate and their
  changes over the window against the MiR200's ``v_max``, ``omega_max``, ``a_max`` and
  ``alpha_max`` times ``tolerance`` (1.02, as the arm's speed monitor), and the sideways speed
  (a differential drive has none) against 1 mm/s.

The RG6's motor work (under 1 J per grasp) is left out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mobigrasp.errors import SimulationError
from mobigrasp.planning.energy import EnergyModel, G
from mobigrasp.sim.world import SimWorld

__all__ = ["MotionMeter", "MotionTotals"]


@dataclass
class MotionTotals:
    """What a :class:`MotionMeter` measured (see the module doc)."""

    energy_arm_J: float = 0.0
    energy_base_kinetic_J: float = 0.0
    base_distance_m: float = 0.0
    base_rotation_rad: float = 0.0
    base_speed_violations: int = 0
    base_accel_violations: int = 0
    base_lateral_violations: int = 0
    base_samples: int = 0
    max_base_speed_ratio: float = 0.0
    max_base_accel_ratio: float = 0.0
    time_s: float = 0.0
    rolling_J_per_m: float = 0.0
    rolling_J_per_rad: float = 0.0

    @property
    def energy_base_J(self) -> float:
        """Kinetic work plus rolling resistance over the distance and angle moved."""
        return (
            self.energy_base_kinetic_J
            + self.rolling_J_per_m * self.base_distance_m
            + self.rolling_J_per_rad * self.base_rotation_rad
        )

    def to_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in self.__dict__.items() if not k.startswith("rolling")}
        out["energy_base_J"] = self.energy_base_J
        out["energy_J"] = self.energy_arm_J + self.energy_base_J
        return out


class MotionMeter:
    """Measures energy, base travel and base limits of everything ``world`` simulates from now
    until :meth:`close` (see the module doc).

    Args:
        world: a scene with DORA.
        energy: rolling resistance and wheel track (default :class:`EnergyModel`).
        sample_steps: physics steps between base-limit samples.
        tolerance: a base speed or acceleration counts as a violation above its limit times
            this.
    """

    def __init__(
        self,
        world: SimWorld,
        *,
        energy: EnergyModel | None = None,
        sample_steps: int = 10,
        tolerance: float = 1.02,
    ) -> None:
        if world.robot is None:
            raise SimulationError("the motion meter needs a scene with the robot")
        self.world, robot = world, world.robot
        m = world.model
        self._arm_v, self._arm_act = robot._arm_v, robot._arm_act
        self._base_q, self._base_v, self._base_act = robot._base_q, robot._base_v, robot._base_act
        self._spec = world.dora.base
        e = energy or EnergyModel()
        base_body = m.body("base").id
        mass = float(m.body_subtreemass[base_body])  # base, arm, gripper
        self.totals = MotionTotals(
            rolling_J_per_m=mass * G * e.rolling_resistance,
            rolling_J_per_rad=mass * G * e.rolling_resistance * e.wheel_track / 2.0,
        )
        self.mass = mass
        self.sample_steps, self.tolerance = int(sample_steps), float(tolerance)
        self._steps = 0
        self._t0 = world.time
        self._last = self._base_speeds()
        world.step_hooks.append(self._on_step)

    def _base_speeds(self) -> tuple[float, float, float]:
        """(forward [m/s], sideways [m/s], yaw rate [rad/s]) of the base."""
        d = self.world.data
        yaw = float(d.qpos[self._base_q[2]])
        xd, yd, wd = d.qvel[self._base_v]
        c, s = np.cos(yaw), np.sin(yaw)
        return float(c * xd + s * yd), float(-s * xd + c * yd), float(wd)

    def _on_step(self) -> None:
        d, t, dt = self.world.data, self.totals, self.world.dt
        tau = d.actuator_force[self._arm_act] + d.qfrc_gravcomp[self._arm_v]
        t.energy_arm_J += dt * float(np.maximum(tau * d.qvel[self._arm_v], 0.0).sum())
        vb = d.qvel[self._base_v]
        t.energy_base_kinetic_J += dt * float(
            np.maximum(d.actuator_force[self._base_act] * vb, 0.0).sum()
        )
        t.base_distance_m += dt * float(np.hypot(vb[0], vb[1]))
        t.base_rotation_rad += dt * abs(float(vb[2]))
        self._steps += 1
        if self._steps % self.sample_steps == 0:
            self._sample(self.sample_steps * dt)

    def _sample(self, window: float) -> None:
        t, b, tol = self.totals, self._spec, self.tolerance
        v, lateral, w = self._base_speeds()
        v0, _, w0 = self._last
        self._last = (v, lateral, w)
        speed = max(abs(v) / b.v_max, abs(w) / b.omega_max)
        accel = max(abs(v - v0) / window / b.a_max, abs(w - w0) / window / b.alpha_max)
        t.base_samples += 1
        t.max_base_speed_ratio = max(t.max_base_speed_ratio, speed)
        t.max_base_accel_ratio = max(t.max_base_accel_ratio, accel)
        t.base_speed_violations += int(speed > tol)
        t.base_accel_violations += int(accel > tol)
        t.base_lateral_violations += int(abs(lateral) > 1e-3)

    def close(self) -> MotionTotals:
        """Stop measuring; the totals, with the simulated time since the meter started."""
        if self._on_step in self.world.step_hooks:
            self.world.step_hooks.remove(self._on_step)
        self.totals.time_s = self.world.time - self._t0
        return self.totals
