"""One fetch trial on an open simulated cell: ours, or the fixed stand-off baseline.

:func:`fetch_in_cell` measures the whole trial with a :class:`~mobigrasp.sim.meter.MotionMeter`
and sums the safety counts of every phase (the Observer's monitor restarts with each
``run_grasp``). The baseline's drive to its stand-off is a rotate-drive-rotate path around the
table (:func:`mobigrasp.planning.plan_base_path`, the planner's margin), each waypoint commanded
in ``odom`` through the cell's guarded robot, as :func:`mobigrasp.pipeline.execute.drive_base`
does for ours.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from mobigrasp.errors import MobigraspError
from mobigrasp.geometry import RigidTransform
from mobigrasp.pipeline import Cell, PipelineConfig, run_grasp
from mobigrasp.pipeline.result import GraspResult
from mobigrasp.planning import plan_base_path
from mobigrasp.planning.collision import Box
from mobigrasp.robot import ODOM_FRAME, planar_pose_matrix
from mobigrasp.sim import SimWorld
from mobigrasp.sim.meter import MotionMeter

__all__ = ["fetch_in_cell"]

#: the Observer's counts that are violations (summed over a trial's phases)
MONITOR_KEYS = ("joint_limit_violations", "speed_limit_violations", "robot_table_collisions")
METER_KEYS = ("base_speed_violations", "base_accel_violations", "base_lateral_violations")


def _table_plane(table: Box) -> tuple[np.ndarray, float, np.ndarray]:
    """(centre (2,), yaw, half sizes (2,)) [m, rad] of a level table box, world."""
    T = table.T_frame_box
    return T[:2, 3].copy(), float(np.arctan2(T[1, 0], T[0, 0])), table.half_extents[:2].copy()


def _localised(result: GraspResult) -> bool:
    """The run's last localisation succeeded (so its base pose is the one the robot has)."""
    fixes = [s.status for s in result.stages if s.name == "localization"]
    return bool(fixes) and fixes[-1] == "ok"


def _drive_to_standoff(
    cell: Cell, scout: GraspResult, goal: tuple[float, float, float], config: PipelineConfig
) -> dict[str, Any]:
    """Plan the base path from the localised pose to ``goal`` (world) and drive it."""
    assert scout.frames is not None
    centre, yaw, half = _table_plane(cell.workspace.table)
    start = scout.frames.base_pose
    path = plan_base_path(
        start, goal, centre, yaw, half, margin=config.motion.margin, room=config.motion.room
    )
    T_world_odom = scout.frames.get("world", ODOM_FRAME)
    envelope = getattr(cell.robot, "envelope", None)
    if envelope is not None:
        envelope.set_T_world_odom(T_world_odom)
    T_odom_world = T_world_odom.inverse()
    for wp in path.waypoints[1:]:
        T = (T_odom_world @ RigidTransform(planar_pose_matrix(*wp), "world", "goal")).matrix
        cell.robot.go_to_pose(
            float(T[0, 3]),
            float(T[1, 3]),
            float(np.arctan2(T[1, 0], T[0, 0])),
            tolerance=config.base_tolerance,
        )
    return {
        "standoff_goal": list(goal),
        "standoff_path_m": float(sum(abs(s.amount) for s in path.segments if s.kind == "drive")),
        "standoff_waypoints": [list(map(float, wp)) for wp in path.waypoints],
    }


def _baseline_goal(scout: GraspResult, cell: Cell, model: Any, standoff: float) -> Any:
    from mobigrasp.experiments.fetch import standoff_pose

    assert scout.pose is not None and scout.pose.T_camera_object is not None
    T_world_object = cell.T_world_camera @ scout.pose.T_camera_object
    v = np.asarray(model.vertices)
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    xy = T_world_object.transform_points(centre[None])[0, :2]
    c, _, half = _table_plane(cell.workspace.table)
    return standoff_pose(xy, 2 * half, standoff, c)


def fetch_in_cell(
    cell: Cell,
    world: SimWorld,
    spec: Any,
    models: Mapping[str, Any],
    grasps: Mapping[str, Any],
    config: PipelineConfig,
    standoff: float,
) -> dict[str, Any]:
    """Run ``spec`` (a :class:`~mobigrasp.experiments.fetch.FetchTrial`) on ``cell``; the
    record's fields from the run (see :func:`mobigrasp.experiments.fetch.run_fetch_trial`)."""
    meter = MotionMeter(world)
    monitor = dict.fromkeys(MONITOR_KEYS, 0)
    extra: dict[str, Any] = {}
    final: GraspResult | None = None
    moves, ran = 0, False

    def add_monitor(safety: Mapping[str, Any]) -> None:
        for k in MONITOR_KEYS:
            monitor[k] += int(safety.get(k, 0))

    if spec.variant == "baseline":
        scout = run_grasp(cell, spec.target, models, grasps, config, dry_run=True)
        extra["scout_stages"] = [s.to_dict() for s in scout.stages]
        if scout.pose is None or scout.pose.T_camera_object is None or not _localised(scout):
            final = scout  # nothing known to drive to: the baseline stops where the run did
        else:
            goal = _baseline_goal(scout, cell, models[spec.target], standoff)
            try:
                extra.update(_drive_to_standoff(cell, scout, goal, config))
                moves += 1
            except MobigraspError as e:
                final = scout
                final.status, final.reason = "failed", f"stand-off drive: {type(e).__name__}: {e}"
            assert cell.observer is not None
            add_monitor(cell.observer.safety())  # the next run resets the monitor
    if final is None:
        final = run_grasp(cell, spec.target, models, grasps, config)
        ran = True
        add_monitor(final.safety)
        moves += final.base_moves
    totals = meter.close()
    record = final.to_dict()
    record["label"] = final.outcome.label if final.outcome is not None else "failure"
    record["label_sensors"] = None if final.outcome_sensors is None else final.outcome_sensors.label
    record["measured"] = totals.to_dict()
    record["violations"] = {**monitor, **{k: getattr(totals, k) for k in METER_KEYS}}
    guard = getattr(cell.robot, "counters", None)
    record["guard"] = {
        "passed": dict(getattr(guard, "passed", {})),
        "refused": dict(getattr(guard, "refused", {})),
    }
    record["base_moves_total"] = moves
    record["base_end"] = list(world.robot.base_pose()) if world.robot is not None else None
    if ran and final.frames is not None and _localised(final):  # its last fix vs the truth
        x, y, yaw = final.frames.base_pose
        tx, ty, tyaw = record["base_end"]
        record["localization_error_m"] = float(np.hypot(x - tx, y - ty))
        record["localization_error_deg"] = float(
            np.degrees(abs(np.angle(np.exp(1j * (yaw - tyaw)))))
        )
    record.update(extra)
    return record
