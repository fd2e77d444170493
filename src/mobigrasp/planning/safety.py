"""The safety envelope: what every robot command must pass before anything moves.

One place checks every motion that reaches a robot, simulated or real
(:class:`GuardedRobot` wraps any :class:`~mobigrasp.robot.Robot`). A refused command raises
:class:`~mobigrasp.errors.SafetyError` naming the limit it breaks, and the robot is not
commanded at all. Checked, for an arm trajectory ``times`` (T,) [s], ``q`` (T, 6) [rad]:

- its shape, finite values, and times starting at 0 and increasing;
- the joint limits at every waypoint;
- the joint speed of every segment (joint-space linear interpolation between waypoints, as
  both the simulated and the real controller play them);
- the joint acceleration at every waypoint, the arm at rest before the first waypoint and after
  the last (a jump from rest to 2 rad/s is refused);
- its start at the arm's current joints;
- the arm's capsules and the hand's boxes against every box of the cell (the table, the camera
  post, ...) and the floor, and the arm against the robot's own base body, at configurations
  dense enough that no link point moves more than twice the margin between two checked ones:
  a link that clears every checked configuration by the margin clears the whole path.

For the gripper: width within the stroke and force within the gripper's range (refused, never
clipped). For the base: speeds within the MiR200's limits, and its footprint clear of the
cell's boxes along the commanded motion and at a goal pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds
from mobigrasp.errors import SafetyError
from mobigrasp.geometry import RigidTransform
from mobigrasp.grasping.hand_boxes import hand_lowest
from mobigrasp.planning.collision import (
    BELOW_TABLE_TOP,
    Box,
    CollisionConfig,
    Scene,
    check_configurations,
    hand_boxes,
    robot_body_box,
)
from mobigrasp.planning.model import PlanningModel
from mobigrasp.robot.joint_trajectory import check_joint_trajectory
from mobigrasp.robot.protocol import ODOM_FRAME, RobotState, planar_pose_matrix
from mobigrasp.robot.specs import UR10Spec

__all__ = ["EnvelopeConfig", "SafetyEnvelope"]

FloatArray = NDArray[np.float64]
_SAMPLES = 9  # points per arm capsule in the quick bound


@dataclass(frozen=True)
class EnvelopeConfig:
    """Limits of the envelope.

    Attributes:
        qdd_max: [rad/s^2] joint acceleration limit (the planner plans at 2.5; UR publishes no
            acceleration limit for joints, so this is the project's own ceiling).
        start_tolerance: [rad] how far the first waypoint may be from the current joints.
        margin: [m] clearance every arm capsule and hand box keeps from the cell's boxes and
            the floor; below the planner's own (5 mm), so every plan it makes passes.
        table_clearance: [m] how far above a box's top the hand must stay while over it.
        base_margin: [m] clearance of the base's footprint from the cell's boxes.
        base_step: [m] spacing of the base poses checked along a base motion.
    """

    qdd_max: float = field(default=4.0, metadata=bounds(0.01, 100.0))
    start_tolerance: float = field(default=0.005, metadata=bounds(1e-6, 0.5))
    margin: float = field(default=0.003, metadata=bounds(0.0, 0.1))
    table_clearance: float = field(default=0.002, metadata=bounds(0.0, 0.1))
    base_margin: float = field(default=0.02, metadata=bounds(0.0, 1.0))
    base_step: float = field(default=0.02, metadata=bounds(0.001, 1.0))


class SafetyEnvelope:
    """The checks of one cell: its robot's model and limits, and its boxes in the world frame.

    Args:
        model: the robot's planning model (kinematics, gripper, arm mount, base).
        arm: the arm's specification (joint names, position and speed limits).
        boxes_world: the cell's boxes (table, camera post, walls), ``world`` frame.
        config: the envelope's limits.
    """

    def __init__(
        self,
        model: PlanningModel,
        arm: UR10Spec,
        boxes_world: tuple[Box, ...] = (),
        config: EnvelopeConfig | None = None,
    ) -> None:
        for b in boxes_world:
            if b.frame != "world":
                raise SafetyError(f"the envelope's boxes are in 'world', got one in {b.frame!r}")
        self.model = model
        self.arm = arm
        self.boxes_world = tuple(boxes_world)
        self.config = config or EnvelopeConfig()
        self._collision = CollisionConfig(
            margin=self.config.margin, table_clearance=self.config.table_clearance
        )
        self._spheres: dict[float, tuple[FloatArray, float]] = {}
        # the base reports its pose in its odometry frame; the boxes are in world. Until the
        # pipeline has localised the base (set_T_world_odom), odom is taken as world, which
        # is exact in simulation and at a real base's start where the cell says so
        self.T_world_odom = RigidTransform(np.eye(4), "world", ODOM_FRAME)

    def set_T_world_odom(self, T_world_odom: RigidTransform) -> None:
        """Where the base's odometry frame lies in the world (from localisation)."""
        if (T_world_odom.parent, T_world_odom.child) != ("world", ODOM_FRAME):
            raise SafetyError(f"need T_world_{ODOM_FRAME}, got {T_world_odom.name}")
        self.T_world_odom = T_world_odom

    def _T_base_world(self, state: RobotState) -> FloatArray:
        return (self.T_world_odom @ state.T_odom_base).inverse().matrix

    def _pose_world(self, state: RobotState) -> tuple[float, float, float]:
        T = (self.T_world_odom @ state.T_odom_base).matrix
        return float(T[0, 3]), float(T[1, 3]), float(np.arctan2(T[1, 0], T[0, 0]))

    # --- arm ------------------------------------------------------------------------------
    def check_trajectory(
        self, times: ArrayLike, q: ArrayLike, state: RobotState
    ) -> tuple[FloatArray, FloatArray]:
        """Checked (times, q) for a robot now in ``state``; SafetyError when refused."""
        t, qs = check_joint_trajectory(
            times,
            q,
            self.arm,
            q_now=state.q,
            start_tolerance=self.config.start_tolerance,
            qdd_max=self.config.qdd_max,
        )
        self.check_path(qs, state)
        return t, qs

    def check_path(self, q: ArrayLike, state: RobotState) -> None:
        """The joint path (T, 6), played linearly between waypoints with the gripper at its
        current width and the base where ``state`` has it, against the cell's boxes.

        Configurations that bounding volumes show clear by a wide margin (capsules as sampled
        points less half their spacing, the hand as its bounding sphere) skip the exact check
        (:func:`~mobigrasp.planning.collision.check_configurations`), which the others get.
        """
        dense = self.dense_path(q)
        width = float(np.clip(state.gripper_width, 0.0, self.model.gripper.max_width))
        T_base_world = self._T_base_world(state)
        boxes = [b.moved(T_base_world, "base") for b in self.boxes_world]
        near = np.flatnonzero(~self._surely_clear(dense, width, boxes))
        if len(near) == 0:
            return
        tables: list[Box | None] = list(boxes) or [None]
        for box in tables:
            scene = Scene(table=box)
            ok, reasons = check_configurations(
                self.model, dense[near], width, scene, self._collision
            )
            if not ok.all() and not self._leaves_band(dense, near, ok, reasons, width):
                k = int(near[np.argmin(ok)])
                raise SafetyError(
                    f"trajectory refused: {reasons[int(np.argmin(ok))]} "
                    f"({100 * k / max(1, len(dense) - 1):.0f} % along the path); nothing was "
                    "sent to the robot"
                )

    def _leaves_band(
        self,
        dense: FloatArray,
        near: NDArray[np.int64],
        ok: NDArray[np.bool_],
        reasons: list[str],
        width: float,
    ) -> bool:
        """Whether the refused configurations of the path ``dense`` (T, 6) (``near[~ok]``) are
        only the hand leaving the table's clearance band: the path starts in it (where the
        robot already is: a hand that closed on a low object, an arm pressed down by the
        fingers), only the band's rule refuses it (never a hit), its first configurations
        are the refused ones, and along them the hand's lowest point never goes lower. A lift
        out of the band moves nothing nearer the table; refusing it would leave the hand there."""
        bad = near[~ok]
        if len(bad) >= len(dense) or not np.array_equal(bad, np.arange(len(bad))):
            return False  # not a prefix from the start, or it never leaves the band
        refused = [r for r, good in zip(reasons, ok, strict=True) if not good]
        if not all(r.startswith(BELOW_TABLE_TOP) for r in refused):
            return False
        w = np.full(len(bad) + 1, width)
        q = dense[: len(bad) + 1]  # and the first clear configuration after them
        low = hand_lowest(self.model.gripper, self.model.grasp_frames(q, w), w)
        return bool(np.all(np.diff(low) >= -1e-6))

    def _surely_clear(self, q: FloatArray, width: float, boxes: list[Box]) -> NDArray[np.bool_]:
        """(N,) True where configuration ``q`` (N, 6) is clear of ``boxes`` (base frame), the
        floor and the base body by more than every clearance of the exact check."""
        cfg, col = self.config, self._collision
        slack = max(cfg.margin, cfg.table_clearance) + col.table_xy_margin + 1e-3
        P, G = self.model.links_and_grasp(q, width)  # (N, 7, 3), (N, 4, 4)
        p0, p1 = P[:, 1:6], P[:, 2:7]  # links 2..6
        s = np.linspace(0.0, 1.0, _SAMPLES)
        pts = p0[..., None, :] + s[:, None] * (p1 - p0)[..., None, :]  # (N, 5, S, 3)
        # a point of a segment is within half a spacing of a sample (distance is 1-Lipschitz)
        reach = np.linalg.norm(p1 - p0, axis=-1) / (2 * (_SAMPLES - 1))  # (N, 5)
        need = np.asarray(self.model.link_radius[1:]) + reach + slack  # (N, 5)
        c_hand = G[:, :3, :3] @ self._hand_sphere(width)[0] + G[:, :3, 3]  # (N, 3)
        r_hand = self._hand_sphere(width)[1] + slack
        clear = np.ones(len(q), dtype=bool)
        body = robot_body_box(self.model)
        for box in [*boxes, body]:
            d = box.distance(pts).min(axis=-1)  # (N, 5)
            far = d > need
            if box is body:  # links 2 and 3 start at the mount on the body
                far[:, :2] = True
            clear &= far.all(axis=1) & (box.distance(c_hand) > r_hand)
        low = (pts[..., 2].min(axis=-1) > need) & (c_hand[:, None, 2] > r_hand)
        return clear & low.all(axis=1)

    def _hand_sphere(self, width: float) -> tuple[FloatArray, float]:
        """Centre (3,) [m, grasp frame] and radius [m] of a sphere holding the whole hand."""
        if width not in self._spheres:
            c, R, h = hand_boxes(self.model, np.eye(4)[None], width)
            signs = np.array(np.meshgrid(*[[-1, 1]] * 3, indexing="ij")).reshape(3, -1).T
            corners = c[0][:, None] + np.einsum("kij,kmj->kmi", R[0], signs[None] * h[0][:, None])
            pts = corners.reshape(-1, 3)
            centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
            self._spheres[width] = (centre, float(np.linalg.norm(pts - centre, axis=1).max()))
        return self._spheres[width]

    def dense_path(self, q: ArrayLike) -> FloatArray:
        """The path (T, 6) with configurations inserted so that no link point and no hand
        point moves more than ``2 * min(margin, table_clearance)`` (at least 1 mm) between two
        of them: every point between two checked configurations is then within that half of
        a checked position, which keeps the clearance."""
        qs = np.asarray(q, dtype=float).reshape(-1, 6)
        P = self._motion_points(qs)  # (T, K, 3)
        step = np.linalg.norm(np.diff(P, axis=0), axis=-1).max(axis=1)  # (T-1,)
        delta = max(2.0 * min(self.config.margin, self.config.table_clearance), 1e-3)
        n = np.maximum(1, np.ceil(step / delta).astype(int))
        seg = np.repeat(np.arange(len(n)), n)
        frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
        inner = qs[seg] + frac[:, None] * (qs[seg + 1] - qs[seg])
        return np.vstack([inner, qs[-1:]])

    def _motion_points(self, q: FloatArray) -> FloatArray:
        """Points whose motion bounds every link's and the hand's: the DH frame origins and
        the hand's bounding sphere's centre and its reach along the approach."""
        links, g = self.model.links_and_grasp(q, self.model.gripper.max_width)
        c, r = self._hand_sphere(self.model.gripper.max_width)
        centre = g[:, :3, :3] @ c + g[:, :3, 3]
        tip = centre + g[:, :3, 0] * r  # the sphere's far end along the approach
        back = centre - g[:, :3, 0] * r
        return np.concatenate([links, centre[:, None], tip[:, None], back[:, None]], axis=1)

    # --- gripper ---------------------------------------------------------------------------
    def check_gripper(self, width: float, force: float) -> None:
        """Width [m] within the stroke and force [N] within the gripper's range."""
        g = self.model.gripper
        if not np.isfinite(width) or not (g.min_width - 1e-9 <= width <= g.max_width + 1e-9):
            raise SafetyError(
                f"gripper command refused: width {width} m is outside the stroke "
                f"[{g.min_width}, {g.max_width}] m"
            )
        if not np.isfinite(force) or not (g.min_force <= force <= g.max_force):
            raise SafetyError(
                f"gripper command refused: force {force} N is outside the gripper's range "
                f"[{g.min_force}, {g.max_force}] N"
            )

    # --- base ------------------------------------------------------------------------------
    def check_drive(self, v: float, omega: float, duration: float, state: RobotState) -> None:
        """A base command (v [m/s], omega [rad/s]) for ``duration`` [s] from ``state``: speeds
        within the base's limits, the footprint clear of the boxes along the arc."""
        b = self.model.base
        if not all(np.isfinite([v, omega, duration])) or duration < 0:
            raise SafetyError(
                f"base command refused: v={v}, omega={omega}, duration={duration} must be "
                "finite, duration >= 0"
            )
        if abs(v) > b.v_max + 1e-9 or abs(omega) > b.omega_max + 1e-9:
            raise SafetyError(
                f"base command refused: v={v:.3f} m/s, omega={omega:.3f} rad/s beyond the "
                f"limits {b.v_max} m/s, {b.omega_max} rad/s"
            )
        x, y, yaw = self._pose_world(state)
        length = abs(v) * duration + 0.5 * b.length * abs(omega) * duration
        n = max(2, int(np.ceil(length / self.config.base_step)) + 1)
        s = np.linspace(0.0, duration, n)
        th = yaw + omega * s
        if abs(omega) < 1e-9:
            px, py = x + v * s * np.cos(yaw), y + v * s * np.sin(yaw)
        else:
            r = v / omega
            px = x + r * (np.sin(th) - np.sin(yaw))
            py = y - r * (np.cos(th) - np.cos(yaw))
        self._check_footprints(np.stack([px, py, th], axis=1), "along the base's motion")

    def check_base_goal(self, x: float, y: float, yaw: float) -> None:
        """A base goal pose (x [m], y [m], yaw [rad] in the odometry frame the base is driven
        in) whose footprint clears the boxes."""
        if not all(np.isfinite([x, y, yaw])):
            raise SafetyError(f"base goal refused: ({x}, {y}, {yaw}) must be finite")
        T = self.T_world_odom.matrix @ planar_pose_matrix(x, y, yaw)
        pose = [T[0, 3], T[1, 3], np.arctan2(T[1, 0], T[0, 0])]
        self._check_footprints(np.array([pose]), "at the base's goal")

    def _check_footprints(self, poses: FloatArray, where: str) -> None:
        """Base poses (N, 3) [m, m, rad]: the footprint's edge points against each box."""
        b = self.model.base
        hx, hy = b.length / 2, b.width / 2
        u = np.linspace(-1.0, 1.0, 9)
        edge = np.concatenate(
            [
                np.stack([u * hx, np.full(9, hy)], 1),
                np.stack([u * hx, np.full(9, -hy)], 1),
                np.stack([np.full(9, hx), u * hy], 1),
                np.stack([np.full(9, -hx), u * hy], 1),
            ]
        )  # (36, 2) base frame
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        wx = poses[:, None, 0] + c[:, None] * edge[:, 0] - s[:, None] * edge[:, 1]
        wy = poses[:, None, 1] + s[:, None] * edge[:, 0] + c[:, None] * edge[:, 1]
        for box in self.boxes_world:
            for z in (0.05, b.top_height):  # the body's bottom and top, above the floor
                p = np.stack([wx, wy, np.full_like(wx, z)], axis=-1)
                d = box.distance(p)
                if np.any(d < self.config.base_margin):
                    k = int(np.argmin(d.min(axis=1)))
                    raise SafetyError(
                        f"base motion refused: the base would come within "
                        f"{1000 * d[k].min():.0f} mm of a cell box {where} (x={poses[k, 0]:.2f}, "
                        f"y={poses[k, 1]:.2f} m; clearance {1000 * self.config.base_margin:.0f} mm)"
                    )
