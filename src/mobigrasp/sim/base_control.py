"""Differential-drive control of the simulated MiR200 (pure numpy).

A differential drive moves only along its heading: every command is a pair (v forward [m/s],
omega [rad/s]); speeds and accelerations are clipped to the base's limits, and
:func:`go_to_pose_command` reaches a pose by turning in place and driving straight (forwards,
or backwards for short moves behind), never sideways.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobigrasp.robot.specs import MiR200Spec

__all__ = ["DiffDriveLimiter", "GoToPoseGains", "go_to_pose_command", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return float((a + np.pi) % (2 * np.pi) - np.pi)


class DiffDriveLimiter:
    """Clips (v, omega) commands to the speed limits and slews them within the acceleration
    limits, one control period ``dt`` [s] at a time."""

    def __init__(self, spec: MiR200Spec, dt: float) -> None:
        self.spec, self.dt = spec, float(dt)
        self.v = 0.0
        self.omega = 0.0

    def reset(self, v: float = 0.0, omega: float = 0.0) -> None:
        self.v, self.omega = float(v), float(omega)

    def step(self, v_cmd: float, omega_cmd: float) -> tuple[float, float]:
        """The (v [m/s], omega [rad/s]) to apply this period."""
        s = self.spec
        v_t = float(np.clip(v_cmd, -s.v_max, s.v_max))
        w_t = float(np.clip(omega_cmd, -s.omega_max, s.omega_max))
        dv, dw = s.a_max * self.dt, s.alpha_max * self.dt
        self.v += float(np.clip(v_t - self.v, -dv, dv))
        self.omega += float(np.clip(w_t - self.omega, -dw, dw))
        return self.v, self.omega


@dataclass(frozen=True)
class GoToPoseGains:
    """Gains of the go-to-pose controller.

    Attributes:
        k_v: forward speed per metre of distance [1/s]. k_w: yaw rate per radian [1/s].
        turn_first: heading error [rad] above which the base turns in place before driving.
        reverse_within: targets behind the base closer than this [m] are reached backwards.
    """

    k_v: float = 1.5
    k_w: float = 3.0
    turn_first: float = 0.25
    reverse_within: float = 0.6


def go_to_pose_command(
    pose: tuple[float, float, float],
    target: tuple[float, float, float],
    spec: MiR200Spec,
    *,
    tolerance: tuple[float, float] = (0.01, 0.02),
    gains: GoToPoseGains | None = None,
) -> tuple[float, float, bool]:
    """One step of the go-to-pose controller: (v_cmd, omega_cmd, reached).

    Args:
        pose, target: (x [m], y [m], yaw [rad]) in the world.
        tolerance: (position [m], heading [rad]).
    """
    g = gains or GoToPoseGains()
    x, y, yaw = pose
    ex, ey = target[0] - x, target[1] - y
    dist = float(np.hypot(ex, ey))
    if dist > tolerance[0]:
        bearing = float(np.arctan2(ey, ex))
        err = wrap_angle(bearing - yaw)
        direction = 1.0
        if abs(err) > np.pi / 2 and dist < g.reverse_within:
            direction, err = -1.0, wrap_angle(err + np.pi)
        w = g.k_w * err
        if abs(err) > g.turn_first:
            return 0.0, w, False
        v_stop = np.sqrt(2.0 * spec.a_max * 0.8 * dist)  # can still stop in time
        v = direction * min(g.k_v * dist, v_stop, spec.v_max) * np.cos(err)
        return float(v), float(w), False
    err = wrap_angle(target[2] - yaw)
    if abs(err) <= tolerance[1]:
        return 0.0, 0.0, True
    return 0.0, g.k_w * err, False
