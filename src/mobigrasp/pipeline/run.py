"""The online pipeline end to end on any cell: see, localise, perceive, choose, move, grasp,
classify.

:func:`run_grasp` composes the stages of :mod:`mobigrasp.pipeline.stages` with the parts of
:mod:`mobigrasp.pipeline.parts` on a :class:`~mobigrasp.pipeline.cell.Cell` (its camera, its
robot through the ``Robot`` protocol, its calibration and workspace; an Observer only to
evaluate). Every stage is timed. When localisation or pose estimation is rejected, or the target
is unknown, the robot does not move and the result says why (``status = "stopped"``). A dry
run perceives and plans against a robot that refuses every command (``status = "planned"``).

The base moves first only when no grasp is reachable from where it stands; it then localises
again and re-plans the arm. The grasps of a symmetric object are tried in every pose its
symmetry makes equivalent to the estimate. Execution: :mod:`mobigrasp.pipeline.execute`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from mobigrasp.errors import MobigraspError, PlanningError
from mobigrasp.geometry import RigidTransform
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import (
    Detection,
    PoseEstimate,
    RGBDFrame,
    detect_objects,
    grasps_in_camera,
)
from mobigrasp.pipeline.cell import Cell
from mobigrasp.pipeline.config import PipelineConfig
from mobigrasp.pipeline.execute import Execution, drive_base
from mobigrasp.pipeline.frames import RunFrames
from mobigrasp.pipeline.outcome import failed_before_lift
from mobigrasp.pipeline.parts import PipelineParts, default_parts
from mobigrasp.pipeline.record import DryRunRobot, NullRecorder, RecordedRobot, Recorder
from mobigrasp.pipeline.result import GraspResult, StageTimer
from mobigrasp.pipeline.stages import (
    PipelineStop,
    crop_workspace,
    estimate_target_pose,
    planning_model_for,
    select_target,
)
from mobigrasp.pipeline.unknown import (
    UNKNOWN,
    PartialCloudGrasper,
    UnknownGrasper,
    select_unknown,
    support_plane,
    truth_name,
)
from mobigrasp.planning import MotionPlan, explain_lines, plan_motion
from mobigrasp.robot import ODOM_FRAME, Robot, planar_pose_matrix

__all__ = ["run_grasp"]


def run_grasp(
    cell: Cell,
    target: str,
    models: Mapping[str, ObjectModel],
    grasps: Mapping[str, GraspSet],
    config: PipelineConfig,
    *,
    parts: PipelineParts | None = None,
    recorder: Recorder | None = None,
    dry_run: bool = False,
    progress: Any = None,
    views: bool = False,
    unknown: UnknownGrasper | None = None,
) -> GraspResult:
    """Grasp object ``target`` with the pipeline ``config`` in ``cell``.

    ``target = "unknown"`` grasps the largest detection identification calls unknown: its
    grasps come from its cloud (the ``unknown`` part, default :class:`PartialCloudGrasper`),
    already in the camera frame, with no pose.

    Args:
        models: the object library's models by name (identification candidates).
        grasps: stored grasps by object name (each in its object's frame, the gripper's).
        parts: the stages' segmenter and localiser (default :func:`default_parts`).
        recorder: receives every frame, stage record, robot state and command.
        dry_run: perceive and plan only; the robot is sent nothing.
        progress: optional callable receiving each :class:`StageRecord` as it completes.
        views: render approach and held-object views into ``result.views`` (Observer only).
        unknown: the part that grasps an unknown detection (target ``unknown`` only).
    """
    result = GraspResult("stopped", "", target, config.name, dry_run=dry_run)
    rec = recorder if recorder is not None else NullRecorder()
    timer = StageTimer(result, progress, rec.stage)
    if cell.observer is not None:
        cell.observer.reset()
    try:
        run = _Run(cell, target, models, grasps, config, result, timer, rec, dry_run)
        run.unknown = unknown if unknown is not None else PartialCloudGrasper()
        run.go(parts or default_parts(cell, config), views)
    except PipelineStop as e:
        result.status, result.reason = "stopped", str(e)
    except MobigraspError as e:
        result.status, result.reason = "failed", f"{type(e).__name__}: {e}"
        if result.outcome is None and not dry_run:
            result.outcome = failed_before_lift(result.reason)
    if cell.observer is not None:
        result.safety = cell.observer.safety()
    return result


def _commanded_robot(robot: Robot, recorder: Recorder, dry_run: bool) -> Robot:
    """The robot as the run commands it: every command recorded; a dry run's refuses all."""
    return DryRunRobot(robot) if dry_run else RecordedRobot(robot, recorder)


def _unsafe_notes(plan: MotionPlan) -> list[str]:
    """Planning's notes that say the plan collides somewhere (an unchecked transfer)."""
    return [n for n in plan.notes if "collide" in n]


def motion_summary(plan: MotionPlan) -> dict[str, Any]:
    """The plan's trajectories, JSON-ready: arm (times [s], q [rad], pieces), base waypoints
    (x [m], y [m], yaw [rad]) in ``world``, and the grasp in the goal base frame."""
    return {
        "arm": {
            "times_s": plan.arm.times.tolist(),
            "q_rad": plan.arm.q.tolist(),
            "pieces": dict(plan.arm_pieces),
        },
        "base_waypoints_world": [list(map(float, wp)) for wp in plan.base_path.waypoints],
        "grasp": {
            "T_base_grasp": np.asarray(plan.grasp.T_base_grasp).tolist(),
            "width_m": plan.grasp.width,
            "width_open_m": plan.grasp.width_open,
        },
    }


class _Run:
    """The state of one run and its steps, in order (:meth:`go`)."""

    def __init__(
        self,
        cell: Cell,
        target: str,
        models: Mapping[str, ObjectModel],
        grasps: Mapping[str, GraspSet],
        config: PipelineConfig,
        result: GraspResult,
        timer: StageTimer,
        recorder: Recorder,
        dry_run: bool,
    ) -> None:
        self.cell, self.target, self.models, self.grasps = cell, target, models, grasps
        self.config, self.result, self.timer, self.recorder = config, result, timer, recorder
        self.dry_run = dry_run
        self.object_frame = "object"  # the target's frame, named by its pose estimate
        self.unknown: UnknownGrasper = PartialCloudGrasper()
        self.truth: str | None = None  # the Observer's name of an unknown target
        self.robot = _commanded_robot(cell.robot, recorder, dry_run)
        self.frames = RunFrames(cell.T_world_camera, planning_model_for(config))
        result.frames = self.frames
        self.base_totals = dict.fromkeys(
            ("base_distance_m", "base_rotation_rad", "energy_base_J", "base_duration_s"), 0.0
        )

    def go(self, parts: PipelineParts, views: bool) -> None:
        if self.config.wrist.enabled and getattr(self.cell, "wrist", None) is None:
            raise PipelineStop(
                "wrist",
                "the wrist step is enabled but the cell has no wrist camera; add one to the "
                "cell (with its hand-eye calibration) or set wrist.enabled = false",
            )
        frame = self.read()
        self.result.frame = frame
        if self.target == UNKNOWN:
            det, g_cam, target_cam = self.perceive_unknown(frame, parts)
        else:
            det, est = self.perceive(frame, parts)
            g_cam = self.grasps_in_camera(est)
            assert est.T_camera_object is not None  # accepted estimates carry a pose
            target_cam = est.T_camera_object.transform_points(self.models[self.target].points)
        self.localize(frame, parts)
        obstacles, target_points = self.obstacles(det, target_cam)
        plan = self.plan(g_cam, obstacles, target_points)
        while plan.base_path.segments and not self.dry_run:
            self.move_base(plan)
            self.localize(self.read(), parts)
            plan = self.plan(g_cam, obstacles, target_points)
        self.accept(plan)
        if self.dry_run:
            self.result.status = "planned"
            self.result.reason = "dry run: perceived and planned; nothing was commanded"
            return
        Execution(
            self.robot,
            self.grab,
            self.cell.observer,
            self.frames,
            self.config,
            self.timer,
            self.result,
            self.recorder,
            table_top=self.cell.workspace.table.top_z,
            speed_scale=self.cell.speed_scale,
            views=views,
            wrist=getattr(self.cell, "wrist", None),
            model=self.models.get(self.target),
            object_frame=self.object_frame,
            truth_name=self.truth,
        ).run(plan, det, frame)

    # --- steps --------------------------------------------------------------------------------
    def grab(self) -> RGBDFrame:
        """A frame from the cell's camera, recorded."""
        frame = self.cell.read()
        self.recorder.frame(frame, self.cell.T_world_camera)
        return frame

    def read(self) -> RGBDFrame:
        with self.timer.stage("frame") as d:
            frame = self.grab()
            d.append(f"{frame.intrinsics.width}x{frame.intrinsics.height}")
        return frame

    def perceive(self, frame: RGBDFrame, parts: PipelineParts) -> tuple[Detection, PoseEstimate]:
        cfg, r = self.config, self.result
        cropped = self.detect(frame, parts)
        with self.timer.stage("target") as d:
            det = select_target(r.detection_list, self.target, sorted(self.models))
            d.append(f"{det.label}: {len(det.points)} points")
        with self.timer.stage("pose") as d:
            model = self.models[self.target]
            est = estimate_target_pose(model, det, cropped, cfg.pose, cfg.identification.pose)
            r.pose = est
            d.append(f"{est.method}: fitness {est.fitness:.2f}, rmse {1000 * est.rmse:.1f} mm")
        assert est.T_camera_object is not None  # accepted estimates carry a pose
        self.frames.set_object(est.T_camera_object)
        self.object_frame = est.T_camera_object.child
        return det, est

    def perceive_unknown(
        self, frame: RGBDFrame, parts: PipelineParts
    ) -> tuple[Detection, GraspSet, np.ndarray]:
        """The largest unknown detection, its grasps in the camera frame and its volume."""
        if self.config.wrist.enabled:
            raise PipelineStop(
                "wrist",
                "the wrist step registers the target's model, and an unknown object has none; "
                "set wrist.enabled = false to grasp it",
            )
        self.detect(frame, parts)
        with self.timer.stage("target") as d:
            det = select_unknown(self.result.detection_list)
            self.truth = truth_name(self.cell.observer, det)
            d.append(f"unknown: {len(det.points)} points")
        with self.timer.stage("grasps from the cloud") as d:
            T_camera_world = self.frames.get(self.frames.camera, "world")
            plane = support_plane(det, T_camera_world, self.cell.workspace.table)
            try:
                found = self.unknown.grasps(
                    det, self.frames.camera, plane, self.frames.model.gripper, frame
                )
            except MobigraspError as e:
                raise PipelineStop("grasps", f"{e}; the robot does not move") from e
            d.append(found.detail or f"{len(found.grasps)} grasps")
        if len(found.grasps) == 0:
            raise PipelineStop("grasps", "no grasp on the unknown object's cloud")
        return det, found.grasps, found.points

    def detect(self, frame: RGBDFrame, parts: PipelineParts) -> RGBDFrame:
        """Crop the frame to the workspace, segment and identify; the cropped frame."""
        cfg, r = self.config, self.result
        with self.timer.stage("workspace crop"):
            T_camera_world = self.frames.get(self.frames.camera, "world")
            table = self.cell.workspace.table
            cropped = crop_workspace(
                frame, T_camera_world, table, margin=cfg.crop.margin, height=cfg.crop.height
            )
        with self.timer.stage("segmentation + identification") as d:
            r.detection_list = detect_objects(
                cropped,
                list(self.models.values()),
                segmenter=parts.segmenter,
                pose_config=cfg.identification.pose,
                identify_config=cfg.identification.identify,
            )
            r.detections = [(x.label, x.score) for x in r.detection_list]
            d.append(", ".join(f"{lab} {s:.2f}" for lab, s in r.detections) or "nothing")
        return cropped

    def grasps_in_camera(self, est: PoseEstimate) -> GraspSet:
        stored = self.grasps.get(self.target)
        if stored is None or len(stored) == 0:
            raise PipelineStop(
                "grasps",
                f"the library holds no grasps of {self.target!r} for the gripper; run "
                f"`mobigrasp objects grasps {self.target}`",
            )
        with self.timer.stage("grasps to camera") as d:
            # the estimate holds only up to the object's symmetry: grasps of every equivalent pose
            g_cam = grasps_in_camera(stored, est, self.models[self.target].symmetry)
            d.append(f"{len(g_cam)} grasps")
        return g_cam

    def localize(self, frame: RGBDFrame, parts: PipelineParts) -> None:
        with self.timer.stage("localization") as d:
            st = self.robot.state()
            self.recorder.state(st)
            fix = parts.localizer.locate(frame, st)
            x, y, yaw = self.frames.set_base(fix.T_world_base)
            self.frames.set_odometry(st.T_odom_base)
            guard = getattr(self.robot, "envelope", None)
            if guard is not None:  # the envelope's boxes are in world, the base in odom
                guard.set_T_world_odom(self.frames.tree.get("world", ODOM_FRAME))
            self.frames.set_joints(st.q, st.gripper_width)
            d.append(f"{fix.detail}; base ({x:.3f}, {y:.3f}, {np.degrees(yaw):.1f} deg)")

    def obstacles(self, det: Detection, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the other detections' points, the target's points: its model at its estimated
        pose, or an unknown object's volume), both (N, 3) [m] in the camera frame: the arm's
        transfer must not sweep through either."""
        others = [x.points for x in self.result.detection_list if x is not det]
        obstacles = np.concatenate(others) if others else np.zeros((0, 3))
        return obstacles, target

    def plan(
        self, g_cam: GraspSet, obstacles_cam: np.ndarray, target_cam: np.ndarray
    ) -> MotionPlan:
        cam, frames = self.frames.camera, self.frames
        with self.timer.stage("grasps to world/base") as d:
            g_world = frames.grasps_in(g_cam, "world")
            obstacles = frames.points_in(obstacles_cam, cam, "world")
            target_world = frames.points_in(target_cam, cam, "world")
            d.append(f"{len(g_world)} grasps, {len(obstacles)} obstacle points")
        with self.timer.stage("grasp choice + base placement") as d:
            plan, chosen, dropped = self._choose(g_world, obstacles, target_world)
            self.result.explain = explain_lines(plan.grasp.records, top=3)
            d.append(
                f"grasp #{chosen} ({plan.grasp.rule}), base {plan.base_distance:.2f} m, arm "
                f"{plan.arm_joint_travel:.2f} rad"
                + (f"; dropped {dropped} (no collision-free transfer)" if dropped else "")
            )
        return plan

    def _choose(
        self, g_world: GraspSet, obstacles: np.ndarray, target_world: np.ndarray
    ) -> tuple[MotionPlan, int, list[int]]:
        """Plan; while planning finds no collision-free transfer to the chosen grasp's
        pre-grasp, drop that grasp and plan again (at most ``max_replans`` times)."""
        st = self.robot.state()
        index = np.arange(len(g_world))  # rows of g_world still in the running
        dropped: list[int] = []
        while True:
            try:
                plan = plan_motion(
                    g_world.subset(index),
                    self.frames.model,
                    self.frames.base_pose,
                    st.q,
                    self.cell.workspace.table,
                    obstacles,
                    target_world=target_world,
                    width_current=st.gripper_width,
                    config=self.config.motion,
                )
            except PlanningError as e:
                raise PipelineStop(
                    "grasp choice", f"no feasible grasp and motion: {e}; the robot does not move"
                ) from e
            chosen = int(index[plan.grasp.index])
            self.result.grasps_world = g_world
            self.result.grasp_records = [
                replace(r, index=int(index[r.index])) for r in plan.grasp.records
            ]
            if not _unsafe_notes(plan) or len(dropped) >= self.config.max_replans:
                return plan, chosen, dropped
            dropped.append(chosen)
            index = index[index != chosen]
            if len(index) == 0:
                return plan, chosen, dropped

    def move_base(self, plan: MotionPlan) -> None:
        r, ex = self.result, self.config
        if r.base_moves >= ex.max_base_moves:
            raise PipelineStop(
                "base motion",
                f"the base moved {r.base_moves} times and "
                "still no grasp is reachable from where it stands",
            )
        with self.timer.stage("base motion") as d:
            drive_base(self.robot, self.frames, plan, ex.base_tolerance)
            r.base_moves += 1
            b = self.base_totals
            b["base_distance_m"] += plan.base_distance
            b["base_rotation_rad"] += plan.base_rotation
            b["energy_base_J"] += plan.energy_base
            b["base_duration_s"] += plan.base_path.duration
            d.append(
                f"to ({plan.base_goal[0]:.2f}, {plan.base_goal[1]:.2f}, "
                f"{np.degrees(plan.base_goal[2]):.0f} deg), {plan.base_distance:.2f} m"
            )

    def accept(self, plan: MotionPlan) -> None:
        """Refuse a plan planning knows to collide; record the plan in the result."""
        bad = _unsafe_notes(plan)
        if bad:
            raise PipelineStop(
                "arm motion",
                f"the planned arm motion is not collision-free: {bad[0]}; the arm does not move",
            )
        r, b = self.result, self.base_totals
        if self.dry_run:  # the plan's own base motion, not yet driven
            b["base_distance_m"], b["base_rotation_rad"] = plan.base_distance, plan.base_rotation
            b["energy_base_J"], b["base_duration_s"] = plan.energy_base, plan.base_path.duration
        r.plan = {**plan.summary(), **b, "base_moves": r.base_moves}
        r.plan["energy_J"] = r.plan["energy_arm_J"] + b["energy_base_J"]
        r.plan["duration_s"] = plan.arm.duration + b["base_duration_s"]
        # the grasp is planned in the base frame at the plan's goal (here, unless it drives)
        T_world_goal = RigidTransform(planar_pose_matrix(*plan.base_goal), "world", "base_goal")
        T_goal_grasp = RigidTransform.from_matrix_projected(
            plan.grasp.T_base_grasp, "base_goal", "grasp"
        )
        T_camera_world = self.frames.get(self.frames.camera, "world")
        r.chosen_grasp = (T_camera_world @ T_world_goal @ T_goal_grasp).matrix
        r.chosen_width = plan.grasp.width
        r.motion = motion_summary(plan)
