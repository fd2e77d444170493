"""Whole-body plans: grasp from where the base stands, or move the base only as much as needed.

:func:`plan_motion` first tries the current base pose. When no grasp passes there, it samples
base poses along the table's edges (facing the table or the object, or side-on, at a few
stand-off distances) and on the straight line from the base towards the object, orders them
by the base travel they need, and runs the full grasp choice
from each, keeping the one with the lowest total cost (``w_base`` x base travel + the grasp's
arm, quality and physics terms). Candidates whose base travel alone costs more than the best
total so far are skipped (branch and bound), so the base moves only as far as it must. The
base then gets a collision-free rotate-drive-rotate path (:mod:`.base_path`), the arm a timed
trajectory (:mod:`.timing`), and the plan its distances, durations and energy (:mod:`.energy`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds
from mobigrasp.errors import PlanningError
from mobigrasp.geometry import RigidTransform
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.planning.arm_motion import (
    ArmMotionConfig,
    arm_motion_energy,
    arm_trajectory,
    plan_transfer,
)
from mobigrasp.planning.base_path import BasePath, _Checker, plan_base_path
from mobigrasp.planning.cartesian import GraspPath
from mobigrasp.planning.collision import Box, Scene, check_configurations
from mobigrasp.planning.energy import EnergyModel, base_energy
from mobigrasp.planning.grasp_choice import GraspChoice, GraspChoiceConfig, choose_grasp
from mobigrasp.planning.model import PlanningModel
from mobigrasp.planning.timing import JointTrajectory
from mobigrasp.robot.protocol import planar_pose_matrix

__all__ = ["BasePlacementConfig", "MotionPlan", "candidate_base_poses", "plan_motion"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BasePlacementConfig:
    """Base pose search and plan settings.

    Attributes:
        standoffs: gaps [m] between the footprint and the table edge to try.
        spacing: spacing [m] of candidate positions along each edge.
        overhang: how far [m] beyond the table's corners the candidates go along an edge.
        margin: clearance [m] kept between base and table when driving.
        w_rotation: metres of travel one radian of base turning counts as.
        max_candidates: full grasp choices run at most (cheapest base motion first).
        max_feasible: stop after this many base poses that give a feasible plan: the rest
            need more base travel, and each full choice there costs a transfer plan (0.1 s).
            Without it, a flat box whose grasps all need a 10 cm base move had 30 of 60
            base poses feasible and planned for 9-17 s; with 4, under 2 s.
        room: (x_min, x_max, y_min, y_max) [m] of the free floor in the world, or None.
        dt: arm trajectory sample period [s].
    """

    standoffs: tuple[float, ...] = (0.06, 0.15, 0.30, 0.45)
    spacing: float = field(default=0.10, metadata=bounds(0.01, 1.0))
    overhang: float = field(default=0.30, metadata=bounds(0.0, 2.0))
    margin: float = field(default=0.05, metadata=bounds(0.0, 0.5))
    w_rotation: float = field(default=0.2, metadata=bounds(0.0, 10.0))
    max_candidates: int = field(default=60, metadata=bounds(1, 10000))
    max_feasible: int = field(default=4, metadata=bounds(1, 10000))
    room: tuple[float, float, float, float] | None = None
    dt: float = field(default=0.008, metadata=bounds(1e-4, 0.1))
    grasp: GraspChoiceConfig = field(default_factory=GraspChoiceConfig)
    energy: EnergyModel = field(default_factory=EnergyModel)


@dataclass(frozen=True)
class MotionPlan:
    """A whole-body plan for one grasp.

    Attributes:
        base_start, base_goal: (x [m], y [m], yaw [rad]) in the world frame.
        base_path: rotate/drive segments from start to goal (empty when the base stays).
        grasp: the chosen grasp, in the goal base frame, with its joint paths and records.
        arm: timed arm trajectory: to the pre-grasp (directly, or ``retract`` up, ``to_via``
            above the pre-grasp and down when the direct move would collide), approach, lift,
            retreat (one piece).
        arm_pieces: where each piece starts in ``arm.times`` (name -> index).
        base_distance: [m] driven; base_rotation: [rad] turned.
        arm_joint_travel: [rad] sum over joints of |dq| along the whole arm trajectory.
        energy_base, energy_arm: [J] estimates (model in :mod:`mobigrasp.planning.energy`).
        duration: [s] base motion then arm motion.
        cost: the total ranking cost.
        notes: anything the plan's user should know. Every piece of ``arm`` is
            collision-checked: a grasp without a collision-free transfer to its pre-grasp is
            never chosen (its next IK branch, the next grasp or base pose is tried instead).
    """

    base_start: tuple[float, float, float]
    base_goal: tuple[float, float, float]
    base_path: BasePath
    grasp: GraspChoice
    arm: JointTrajectory
    arm_pieces: dict[str, int]
    base_distance: float
    base_rotation: float
    arm_joint_travel: float
    energy_base: float
    energy_arm: float
    duration: float
    cost: float
    notes: tuple[str, ...] = ()

    @property
    def energy(self) -> float:
        return self.energy_base + self.energy_arm

    def arm_segment(self, first: str, last: str | None = None) -> JointTrajectory:
        """The arm trajectory from piece ``first`` through piece ``last`` (default ``first``),
        times restarted at 0: for execution with gripper actions in between, e.g.
        ``arm_segment(next(iter(arm_pieces)), "approach")``, close, ``arm_segment("lift",
        "retreat")``.
        """
        names = list(self.arm_pieces)
        last = last or first
        for n in (first, last):
            if n not in self.arm_pieces:
                raise PlanningError(f"no arm piece {n!r}; pieces: {', '.join(names)}")
        i0, i1 = names.index(first), names.index(last)
        if i1 < i0:
            raise PlanningError(f"arm piece {last!r} comes before {first!r}")
        k0 = self.arm_pieces[first]
        k1 = self.arm_pieces[names[i1 + 1]] if i1 + 1 < len(names) else len(self.arm.times) - 1
        sl = slice(k0, k1 + 1)
        t = self.arm.times[sl] - self.arm.times[k0]
        return JointTrajectory(t, self.arm.q[sl], self.arm.qd[sl], self.arm.qdd[sl])

    @property
    def T_world_base_goal(self) -> RigidTransform:
        return RigidTransform(planar_pose_matrix(*self.base_goal), "world", "base")

    def summary(self) -> dict[str, float | int | str]:
        """The plan's figures as a flat dict (for logs and experiment tables)."""
        return {
            "grasp_index": self.grasp.index,
            "rule": self.grasp.rule,
            "base_distance_m": self.base_distance,
            "base_rotation_rad": self.base_rotation,
            "arm_joint_travel_rad": self.arm_joint_travel,
            "energy_base_J": self.energy_base,
            "energy_arm_J": self.energy_arm,
            "energy_J": self.energy,
            "duration_s": self.duration,
            "cost": self.cost,
        }


def _table_frame(table: Box) -> tuple[FloatArray, float, FloatArray]:
    T = table.T_frame_box
    if abs(T[2, 2] - 1.0) > 1e-6:
        raise PlanningError("base placement needs a level table (box z axis up)")
    return T[:2, 3].copy(), float(np.arctan2(T[1, 0], T[0, 0])), table.half_extents[:2].copy()


def candidate_base_poses(
    table: Box,
    model: PlanningModel,
    config: BasePlacementConfig | None = None,
    target_xy: ArrayLike | None = None,
) -> FloatArray:
    """Base poses (K, 3) (x, y, yaw) along the table's edges, free of the table and in the room.

    On each edge: facing the table (base x towards it) and side-on both ways, at each
    stand-off, every ``spacing`` metres along the edge; with ``target_xy`` (2,) [m] also facing
    the object (kept where the footprint clears the table).
    """
    cfg = config or BasePlacementConfig()
    c, yaw_t, h = _table_frame(table)
    L2, W2 = model.base.length / 2.0, model.base.width / 2.0
    Rt = np.array([[np.cos(yaw_t), -np.sin(yaw_t)], [np.sin(yaw_t), np.cos(yaw_t)]])
    target = None if target_xy is None else np.asarray(target_xy, dtype=float).reshape(2)
    out = []
    for normal, tangent, depth, half_len in (
        ((1, 0), (0, 1), h[0], h[1]),
        ((-1, 0), (0, 1), h[0], h[1]),
        ((0, 1), (1, 0), h[1], h[0]),
        ((0, -1), (1, 0), h[1], h[0]),
    ):
        n_t, t_t = np.asarray(normal, float), np.asarray(tangent, float)
        face = float(np.arctan2(-n_t[1], -n_t[0]))  # base x pointing into the table
        m = int(np.floor((half_len + cfg.overhang) / cfg.spacing))
        for u in np.arange(-m, m + 1) * cfg.spacing:
            for yaw_local, half_depth in (
                (face, L2),
                (face + np.pi / 2, W2),
                (face - np.pi / 2, W2),
            ):
                for s in cfg.standoffs:
                    p_local = n_t * (depth + half_depth + s) + t_t * u
                    out.append([*(c + Rt @ p_local), yaw_local + yaw_t])
            if target is not None:
                for s in cfg.standoffs:
                    p = c + Rt @ (n_t * (depth + L2 + s) + t_t * u)
                    out.append([*p, float(np.arctan2(*(target - p)[::-1]))])
    P = np.array(out)
    chk = _Checker(c, yaw_t, h, model.base, 0.0)
    keep = np.array([chk.pose_free(p[:2], float(p[2])) for p in P])
    if cfg.room is not None:
        x0, x1, y0, y1 = cfg.room
        r = np.hypot(L2, W2)
        keep &= (
            (P[:, 0] - r >= x0) & (P[:, 0] + r <= x1) & (P[:, 1] - r >= y0) & (P[:, 1] + r <= y1)
        )
    P = P[keep]
    P[:, 2] = (P[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return P


def _arm_clear_while_driving(
    model: PlanningModel,
    q0: FloatArray,
    w0: float,
    world: Scene,
    path: BasePath,
    cfg: BasePlacementConfig,
) -> str:
    """ "" or why the arm, held at ``q0`` while the base drives, would hit the table or objects.

    Checked at every end of every base segment (the goal included): the base footprint's own
    clearance is the path planner's job, this covers the arm reaching beyond the footprint.
    """
    wp = path.waypoints
    for x, y, yaw in wp[1:]:
        T_wb = planar_pose_matrix(float(x), float(y), float(yaw))
        scene = world.moved(np.linalg.inv(T_wb), "base")
        ok, why = check_configurations(model, q0, w0, scene, cfg.grasp.collision)
        if not ok[0]:
            return (
                f"with the arm held at its current joints while driving, at base pose "
                f"({x:.2f}, {y:.2f}, {yaw:.2f}) {why[0]}; tuck the arm first"
            )
    return ""


def _line_candidates(
    start: FloatArray,
    centre: FloatArray,
    table: Box,
    model: PlanningModel,
    cfg: BasePlacementConfig,
) -> FloatArray:
    """Poses on the straight line from the start towards the object, every ``spacing`` metres,
    keeping the start heading or facing the object: driving straight in and stopping as soon as
    the arm reaches is often the least base motion."""
    d = centre[:2] - start[:2]
    dist = float(np.linalg.norm(d))
    if dist < 1e-6:
        return np.zeros((0, 3))
    face = float(np.arctan2(d[1], d[0]))
    t = np.arange(cfg.spacing, dist, cfg.spacing)
    pts = start[:2] + t[:, None] * d / dist
    out = np.array([[*p, y] for p in pts for y in (float(start[2]), face)]).reshape(-1, 3)
    c, yaw_t, h = _table_frame(table)
    chk = _Checker(c, yaw_t, h, model.base, 0.0)
    keep = np.array([chk.pose_free(p[:2], float(p[2])) for p in out], dtype=bool)
    if cfg.room is not None and len(out):
        x0, x1, y0, y1 = cfg.room
        r = np.hypot(model.base.length / 2.0, model.base.width / 2.0)
        keep &= (
            (out[:, 0] - r >= x0)
            & (out[:, 0] + r <= x1)
            & (out[:, 1] - r >= y0)
            & (out[:, 1] + r <= y1)
        )
    return out[keep]


def _refuse_impossible(
    grasps: GraspSet, table: Box, cfg: BasePlacementConfig, model: PlanningModel
) -> None:
    centre = np.median(grasps.centers, axis=0)
    if cfg.room is not None:
        x0, x1, y0, y1 = cfg.room
        if not (x0 <= centre[0] <= x1 and y0 <= centre[1] <= y1):
            raise PlanningError(
                f"the object at ({centre[0]:.2f}, {centre[1]:.2f}) m is outside the room "
                f"x [{x0}, {x1}], y [{y0}, {y1}] m: the base cannot get there"
            )
    local = (centre - table.T_frame_box[:3, 3]) @ table.T_frame_box[:3, :3]
    over = np.all(np.abs(local[:2]) <= table.half_extents[:2])
    if over and centre[2] < table.top_z:
        raise PlanningError(
            f"the object's centre is {table.top_z - centre[2]:.2f} m below the table top, under "
            "the table: the hand may not go below the table top, so no base pose helps"
        )
    reach = abs(model.kin.a[1]) + abs(model.kin.a[2]) + float(model.gripper.tcp_depth(0.0))
    top = model.T_base_arm[2, 3] + model.kin.d[0] + reach
    if centre[2] > top:
        raise PlanningError(
            f"the object at z = {centre[2]:.2f} m is above the arm's reach (about {top:.2f} m)"
        )


def plan_motion(
    grasps_world: GraspSet,
    model: PlanningModel,
    base_pose: ArrayLike,
    q_current: ArrayLike,
    table: Box,
    obstacles_world: ArrayLike | None = None,
    *,
    target_world: ArrayLike | None = None,
    width_current: float | None = None,
    config: BasePlacementConfig | None = None,
) -> MotionPlan:
    """Plan base motion (only if needed), grasp and arm motion for grasps in the world frame.

    Args:
        grasps_world: candidate grasps, frame ``world``.
        base_pose: current base (x [m], y [m], yaw [rad]) in the world.
        q_current: (6,) [rad] current arm joints.
        table: the table box in the world frame.
        obstacles_world: (M, 3) [m] points of the other objects, world frame.
        target_world: (K, 3) [m] surface points of the object to grasp (its model at the
            estimated pose), world frame: an obstacle for the arm's transfer to the pre-grasp
            and while the base drives, not for the grasp's own straight approach, close and
            lift (the fingers must reach around it). None: the transfer ignores the target,
            and a joint move may sweep the hand through it.

    Raises:
        PlanningError: the object cannot be reached from any base pose (outside the room, under
            the table, above the arm) or no sampled base pose gives a feasible grasp; the message
            says why and lists the best attempts.
    """
    cfg = config or BasePlacementConfig()
    if grasps_world.frame != "world":
        raise PlanningError(
            f"plan_motion needs grasps in frame 'world', got '{grasps_world.frame}'"
        )
    if table.frame != "world":
        raise PlanningError(f"plan_motion needs the table in frame 'world', got '{table.frame}'")
    if len(grasps_world) == 0:
        raise PlanningError("no grasps to plan for")
    _refuse_impossible(grasps_world, table, cfg, model)
    start = np.asarray(base_pose, dtype=float).reshape(3)
    q0 = np.asarray(q_current, dtype=float).reshape(6)
    pts = np.zeros((0, 3)) if obstacles_world is None else np.asarray(obstacles_world, float)
    world = Scene(table=table, obstacles=pts, frame="world")
    target = np.zeros((0, 3)) if target_world is None else np.asarray(target_world, float)
    # the target is in the way of every motion but the grasp's own approach, close and lift
    obstacles_all = np.concatenate([pts.reshape(-1, 3), target.reshape(-1, 3)])
    world_all = Scene(table=table, obstacles=obstacles_all, frame="world")
    tc, tyaw, th = _table_frame(table)
    w0 = model.gripper.max_width if width_current is None else float(width_current)

    arm_cfg = ArmMotionConfig(
        dt=cfg.dt, cartesian=cfg.grasp.cartesian, collision=cfg.grasp.collision
    )
    transfers: dict[int, list[tuple[str, JointTrajectory]]] = {}  # id(GraspPath) -> pieces

    def attempt(pose: FloatArray, est: float) -> tuple[GraspChoice, Scene]:
        T_wb = RigidTransform(planar_pose_matrix(*pose), "world", "base")
        scene = world.moved(T_wb.inverse().matrix, "base")
        scene_transfer = world_all.moved(T_wb.inverse().matrix, "base")
        g = grasps_world.transformed(T_wb.inverse())

        def reachable(path: GraspPath) -> str:
            """Empty when the arm has a collision-free transfer to the path's pre-grasp."""
            try:
                transfers[id(path)] = plan_transfer(
                    model,
                    q0,
                    w0,
                    path.q_pregrasp,
                    path.T_base_pregrasp,
                    path.width_open,
                    scene_transfer,
                    arm_cfg,
                )
            except PlanningError as e:
                return f"transfer to the pre-grasp: {e}"
            return ""

        choice = choose_grasp(
            g,
            model,
            q0,
            scene,
            width_current=width_current,
            config=cfg.grasp,
            base_distance=est,
            accept_path=reachable,
        )
        return choice, scene_transfer  # the scene the arm's transfer is planned in

    best: tuple[float, FloatArray, GraspChoice, Scene, BasePath] | None = None
    errors: list[str] = []
    try:
        choice, scene = attempt(start, 0.0)
        best = (choice.cost, start, choice, scene, BasePath(()))
    except PlanningError as e:
        errors.append(f"from the current pose: {e}")
        centre = np.median(grasps_world.centers, axis=0)
        cands = np.concatenate(
            [
                candidate_base_poses(table, model, cfg, centre[:2]),
                _line_candidates(start, centre, table, model, cfg),
            ]
        )
        yaw_d = np.abs((cands[:, 2] - start[2] + np.pi) % (2 * np.pi) - np.pi)
        est = np.linalg.norm(cands[:, :2] - start[:2], axis=1) + cfg.w_rotation * yaw_d
        # cheap reach filter: the grasps' centre within the arm's horizontal reach
        mount = model.T_base_arm[:2, 3]
        c, s = np.cos(cands[:, 2]), np.sin(cands[:, 2])
        arm_xy = cands[:, :2] + np.stack(
            [c * mount[0] - s * mount[1], s * mount[0] + c * mount[1]], axis=1
        )
        reach = abs(model.kin.a[1]) + abs(model.kin.a[2]) + float(model.gripper.tcp_depth(0.0))
        near = np.linalg.norm(arm_xy - centre[:2], axis=1) <= reach
        order = [i for i in np.argsort(est, kind="stable") if near[i]]
        tried = feasible = 0
        for i in order:
            w_base = cfg.grasp.w_base
            if best is not None and w_base * est[i] >= best[0]:
                break  # no cheaper base pose is left
            if tried >= cfg.max_candidates or feasible >= cfg.max_feasible:
                break
            tried += 1
            try:
                choice, scene = attempt(cands[i], float(est[i]))
                path = plan_base_path(
                    start,
                    cands[i],
                    tc,
                    tyaw,
                    th,
                    model.base,
                    margin=cfg.margin,
                    w_rotation=cfg.w_rotation,
                    room=cfg.room,
                )
            except PlanningError as e:
                if len(errors) < 4:
                    errors.append(f"from base pose {np.round(cands[i], 2).tolist()}: {e}")
                continue
            why = _arm_clear_while_driving(model, q0, w0, world_all, path, cfg)
            if why:
                if len(errors) < 4:
                    errors.append(f"from base pose {np.round(cands[i], 2).tolist()}: {why}")
                continue
            feasible += 1
            travel = path.distance + cfg.w_rotation * path.rotation
            total = choice.cost + w_base * (travel - est[i])
            if best is None or total < best[0]:
                best = (total, cands[i], choice, scene, path)
        if best is None:
            raise PlanningError(
                f"no base pose makes a grasp feasible ({tried} of {len(cands)} base poses along "
                f"the table tried, {int(near.sum())} within reach of the object). "
                + " | ".join(errors)
            ) from None
    total, goal, choice, scene, path = best
    arm, starts = arm_trajectory(
        model, choice, q0, w0, scene, arm_cfg, transfer=transfers.get(id(choice.path))
    )
    mass = model.base.mass + float(np.sum(model.kin.link_masses)) + cfg.energy.gripper_mass
    return MotionPlan(
        base_start=(float(start[0]), float(start[1]), float(start[2])),
        base_goal=(float(goal[0]), float(goal[1]), float(goal[2])),
        base_path=path,
        grasp=choice,
        arm=arm,
        arm_pieces=starts,
        base_distance=path.distance,
        base_rotation=path.rotation,
        arm_joint_travel=float(np.abs(np.diff(arm.q, axis=0)).sum()),
        energy_base=base_energy(path, mass, cfg.energy, (model.base.length, model.base.width)),
        energy_arm=arm_motion_energy(model, arm, starts, cfg.energy),
        duration=path.duration + arm.duration,
        cost=float(total),
    )
