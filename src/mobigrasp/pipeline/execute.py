"""Execution of a whole-body plan through the Robot protocol, and the outcome's measurements.

Base motion: the plan's waypoints (``world``) become goals in the base's odometry frame through
the run's frame tree (``T_odom_world``), so a localisation error does not become a driving
error. Arm: each planned trajectory is played from where the arm really is (:func:`follow`),
slowed by the cell's speed scale. The grasp: retract (when planning needed a via point), open,
approach, close, lift, a fresh frame, hold, retreat. The outcome is judged from the sensors
always (:mod:`mobigrasp.pipeline.sensor_outcome`) and, on a cell with an Observer, from the
ground truth too (:mod:`mobigrasp.pipeline.outcome`).

With the wrist step (``PipelineConfig.wrist``, a cell with a wrist camera) the arm first stops
at the pre-grasp; the wrist camera measures the object (:func:`mobigrasp.pipeline.wrist.look`),
the chosen grasp moves with the measured correction and its straight approach, lift and
retreat are planned again from where the arm stands.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mobigrasp.errors import PlanningError, SimulationError
from mobigrasp.geometry import RigidTransform
from mobigrasp.grasping.gripper import gravity_lever, grip_force_for
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import Detection, RGBDFrame
from mobigrasp.pipeline.cell import Observer, WristCamera
from mobigrasp.pipeline.config import PipelineConfig
from mobigrasp.pipeline.frames import RunFrames
from mobigrasp.pipeline.outcome import PoseTrace, classify_outcome
from mobigrasp.pipeline.record import Recorder
from mobigrasp.pipeline.result import GraspResult, StageTimer
from mobigrasp.pipeline.sensor_outcome import (
    GripReading,
    SensorTrace,
    bottom_pixels,
    classify_from_sensors,
    points_between_fingers,
    still_there_fraction,
)
from mobigrasp.pipeline.stages import PipelineStop
from mobigrasp.pipeline.wrist import WristRefusal, look
from mobigrasp.planning import MotionPlan, plan_grasp_path, time_path
from mobigrasp.robot import ODOM_FRAME, Robot, RobotState, planar_pose_matrix

__all__ = ["Execution", "drive_base", "execution_pieces", "follow"]


def execution_pieces(
    plan: MotionPlan, stop_at_pregrasp: bool = False
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(times from 0, q) of the pieces executed one by one: ``retract`` (the hand rising with
    its current opening, when planning needed a via point), ``approach`` (the transfer to the
    pre-grasp and the straight approach, hand open), ``lift`` and ``retreat``.
    ``stop_at_pregrasp``: the transfer to the pre-grasp is a piece of its own, ``transfer``,
    and ``approach`` is the straight line only."""
    t, q, s = plan.arm.times, plan.arm.q, plan.arm_pieces
    first = s.get("to_via", 0) if "retract" in s else 0
    cuts = {
        "retract": (0, first),
        "approach": (first, s["lift"]),
        "lift": (s["lift"], s["retreat"]),
        "retreat": (s["retreat"], len(t) - 1),
    }
    if stop_at_pregrasp:
        cuts = {
            "retract": (0, first),
            "transfer": (first, s["approach"]),
            **{k: v for k, v in cuts.items() if k != "retract"},
        }
        cuts["approach"] = (s["approach"], s["lift"])
    out = {}
    for name, (a, b) in cuts.items():
        if b > a:
            out[name] = (t[a : b + 1] - t[a], q[a : b + 1])
    return out


def follow(robot: Any, times: ArrayLike, q: ArrayLike, speed_scale: float = 1.0) -> None:
    """Play a planned joint trajectory from where the arm really is, ``speed_scale`` (0, 1]
    times as fast as planned.

    Contact (closing on a heavy object) or a controller still settling can leave the arm a few
    hundredths of a radian off the planned start, which the robot rightly refuses. The arm is
    first brought to the planned start by a slow straight joint move (<= 0.25 rad/s, far below
    every UR10 limit), then the trajectory is played as planned, from where the arm then is:
    any offset left fades out linearly over its first 0.5 s.
    """
    q = np.asarray(q, dtype=float)
    t = np.asarray(times, dtype=float) / speed_scale
    q_now = np.asarray(robot.state().q, dtype=float)
    gap = float(np.max(np.abs(q[0] - q_now)))
    if gap > 1e-3:
        robot.execute_trajectory([0.0, max(0.3, 4.0 * gap) / speed_scale], [q_now, q[0]])
        q_now = np.asarray(robot.state().q, dtype=float)
    # what is left (the fingers still pressing on the object push the arm a few mrad off the
    # start it was just brought to) fades out over the first half second of the trajectory
    ramp = np.clip(1.0 - (t - t[0]) / min(0.5, max(t[-1] - t[0], 1e-9)), 0.0, 1.0)
    robot.execute_trajectory(t, q + ramp[:, None] * (q_now - q[0]))


def drive_base(
    robot: Robot, frames: RunFrames, plan: MotionPlan, tolerance: tuple[float, float]
) -> None:
    """Follow the base path's waypoints (``world``), each commanded in ``odom``."""
    T_odom_world = frames.get(ODOM_FRAME, "world")
    for wp in plan.base_path.waypoints[1:]:
        T_goal = (T_odom_world @ RigidTransform(planar_pose_matrix(*wp), "world", "goal")).matrix
        yaw = float(np.arctan2(T_goal[1, 0], T_goal[0, 0]))
        robot.go_to_pose(float(T_goal[0, 3]), float(T_goal[1, 3]), yaw, tolerance=tolerance)


class Execution:
    """One grasp, executed and judged (see the module doc).

    Args:
        robot: the robot to command (as the run hands it: recorded).
        read: a fresh camera frame (recorded).
        observer: the cell's Observer, or None.
        table_top: [m] the table's top in ``world``.
        speed_scale: the cell's arm speed scale.
        wrist: the cell's wrist camera, for the wrist step (``config.wrist.enabled``).
        model: the target's model (the wrist step registers it); None for an unknown object.
        object_frame: the target's frame in ``frames``.
        truth_name: the Observer's name of the object (``result.target`` when None; an
            unknown target's is found from the masks).
    """

    def __init__(
        self,
        robot: Robot,
        read: Callable[[], RGBDFrame],
        observer: Observer | None,
        frames: RunFrames,
        config: PipelineConfig,
        timer: StageTimer,
        result: GraspResult,
        recorder: Recorder,
        *,
        table_top: float,
        speed_scale: float = 1.0,
        views: bool = False,
        wrist: WristCamera | None = None,
        model: ObjectModel | None = None,
        object_frame: str = "object",
        truth_name: str | None = None,
    ) -> None:
        self.wrist = wrist if config.wrist.enabled else None
        if config.wrist.enabled and (wrist is None or model is None):
            raise PipelineStop(
                "wrist",
                "the wrist step is enabled but the cell has no wrist camera; add one to the "
                "cell (with its hand-eye calibration) or set wrist.enabled = false",
            )
        self.model, self.object_frame = model, object_frame
        self.truth_name = truth_name if truth_name is not None else result.target
        self.table_top = float(table_top)
        self.robot, self.read, self.observer = robot, read, observer
        self.frames, self.config, self.timer, self.result = frames, config, timer, result
        self.recorder, self.speed_scale, self.views = recorder, speed_scale, views
        self.hand: dict[str, RigidTransform] = {}
        self.obj: dict[str, RigidTransform] = {}

    @property
    def grip_force(self) -> float:
        """[N] the closing force: ``grip_force``, or from the model's weight and its moment
        about the chosen grasp's closing axis at the estimated pose (the config's
        ``grip_force_rule``)."""
        if self.config.grip_force_rule == "fixed" or self.model is None:
            return self.config.grip_force
        phys = self.model.physical
        return grip_force_for(
            phys.mass,
            phys.friction[0],
            self.frames.model.gripper,
            self.config.grip_safety,
            lever=self._lever(),
            torsion=phys.friction[1],
        )

    def _lever(self) -> float:
        """[m] the weight's lever about the chosen grasp's closing axis (0 without a pose)."""
        est, T_camera_grasp = self.result.pose, self.result.chosen_grasp
        if self.model is None or est is None or est.T_camera_object is None:
            return 0.0
        if T_camera_grasp is None:
            return 0.0
        com = est.T_camera_object.transform_points(
            np.asarray(self.model.physical.center_of_mass, dtype=float)[None]
        )[0]
        down = self.frames.get(self.frames.camera, "world").rotation @ np.array([0.0, 0.0, -1.0])
        return gravity_lever(T_camera_grasp, com, down)

    def run(self, plan: MotionPlan, target: Detection, first_frame: RGBDFrame) -> None:
        """Execute ``plan`` on the object ``target`` seen in ``first_frame``."""
        pieces = execution_pieces(plan, stop_at_pregrasp=self.wrist is not None)
        self._play(pieces, "retract", "via point above the pre-grasp")
        with self.timer.stage("open") as d:
            self.robot.set_gripper(plan.grasp.width_open, self.grip_force)
            d.append(f"{1000 * plan.grasp.width_open:.0f} mm, grip force {self.grip_force:.0f} N")
        if self.wrist is not None:
            self._play(pieces, "transfer", "to the pre-grasp")
            pieces = self._wrist_step(plan, pieces, target)
        self._play(pieces, "approach", snapshot="open")
        self._view("approach", "open")
        closed = self._close()
        self._play(pieces, "lift", snapshot="lifted")
        still, between = self._look(target, first_frame)
        held, touching = self._hold()
        self._view("held", "held")
        self._judge(plan, closed, held, still, between, touching)
        self._play(pieces, "retreat")

    # --- steps --------------------------------------------------------------------------------
    def _wrist_step(
        self,
        plan: MotionPlan,
        pieces: dict[str, tuple[np.ndarray, np.ndarray]],
        target: Detection,
    ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Look from the pre-grasp; the approach, lift and retreat of the corrected grasp
        (the planned ones when the correction is negligible)."""
        assert self.wrist is not None and self.model is not None
        cfg, fr = self.config.wrist, self.frames
        with self.timer.stage("wrist frame") as d:
            frames = [self.wrist.read() for _ in range(cfg.frames)]
            K = frames[0].intrinsics
            d.append(f"{len(frames)} x {K.width}x{K.height}")
        with self.timer.stage("wrist look") as d:
            st = self._state()
            fr.set_joints(st.q, st.gripper_width)
            T_flange_obj = fr.get("flange", self.object_frame).matrix
            fixed = fr.points_in(target.points, fr.camera, self.object_frame)
            try:
                seen = look(
                    frames,
                    self.model,
                    T_flange_camera=self.wrist.T_flange_camera,
                    T_flange_object_pred=T_flange_obj,
                    T_world_flange=fr.get("world", "flange").matrix,
                    table_top=self.table_top,
                    hand_depth=float(fr.T_flange_tcp(plan.grasp.width_open)[2, 3])
                    + cfg.finger_clearance,
                    fixed_points_object=fixed,
                    config=cfg,
                )
            except WristRefusal as e:
                raise PipelineStop("wrist look", str(e)) from None
            self.result.wrist = {**seen.summary(), **self._wrist_truth(T_flange_obj, seen)}
            d.append(
                f"{seen.points} points, fitness {seen.fitness:.2f}; correction "
                f"{1000 * seen.correction_m:.1f} mm / {seen.correction_deg:.2f} deg; surface "
                f"unseen {100 * seen.gap_fixed:.0f} -> {100 * seen.gap_completed:.0f} %"
            )
        if seen.correction_m < cfg.min_correction and seen.correction_deg < cfg.min_correction_deg:
            return pieces
        with self.timer.stage("wrist re-plan") as d:
            T_base_obj = fr.get("base", "flange").matrix @ T_flange_obj
            # the object's (and so the grasp's) move, seen in the base frame
            M = T_base_obj @ seen.correction @ np.linalg.inv(T_base_obj)
            G = M @ np.asarray(plan.grasp.T_base_grasp)
            w_closed = float(
                np.clip(plan.grasp.width, fr.model.gripper.min_width, fr.model.gripper.max_width)
            )
            try:
                path = plan_grasp_path(
                    fr.model,
                    G,
                    plan.grasp.width_open,
                    w_closed,
                    np.asarray(st.q, dtype=float),
                    self.config.motion.grasp.cartesian,
                )
            except PlanningError as e:
                raise PipelineStop(
                    "wrist re-plan",
                    f"the corrected grasp has no straight approach: {e}; the arm stays at the "
                    "pre-grasp",
                ) from None
            out = dict(pieces)
            for name, seg in path.segments.items():
                if len(seg) < 2 and name == "retreat":
                    out.pop("retreat", None)
                    continue
                traj = time_path(fr.model.kin, seg, dt=self.config.motion.dt)
                out[name] = (traj.times - traj.times[0], traj.q)
            d.append(f"{len(path.approach)} + {len(path.lift)} + {len(path.retreat)} poses")
        return out

    def _wrist_truth(self, T_flange_pred: np.ndarray, seen: Any) -> dict[str, float]:
        """On a simulated cell: the error of the object's centre (its box's; a symmetric
        object's equivalent poses share it) in the flange frame before and after the wrist
        step [mm], from the ground truth's object and flange poses."""
        if self.observer is None or self.model is None:
            return {}
        T_flange_true = (
            self.observer.T_world_hand().inverse() @ self.observer.T_world_object(self.truth_name)
        ).matrix
        c = np.append(self.model.bounds.mean(axis=0), 1.0)
        truth = T_flange_true @ c
        return {
            "error_before_mm": 1000 * float(np.linalg.norm((T_flange_pred @ c - truth)[:3])),
            "error_after_mm": 1000
            * float(np.linalg.norm((seen.T_flange_object.matrix @ c - truth)[:3])),
        }

    def _state(self) -> RobotState:
        st = self.robot.state()
        self.recorder.state(st)
        return st

    def _snapshot(self, instant: str) -> None:
        if self.observer is not None:
            self.hand[instant] = self.observer.T_world_hand()
            self.obj[instant] = self.observer.T_world_object(self.truth_name)

    def _play(
        self,
        pieces: dict[str, tuple[np.ndarray, np.ndarray]],
        name: str,
        note: str = "",
        snapshot: str | None = None,
    ) -> None:
        if name not in pieces:
            if snapshot is not None:
                with self.timer.stage(name):
                    self._snapshot(snapshot)
            return
        times, q = pieces[name]
        with self.timer.stage(name) as d:
            follow(self.robot, times, q, speed_scale=self.speed_scale)
            self._state()
            if snapshot is not None:
                self._snapshot(snapshot)
            d.append(f"{times[-1] / self.speed_scale:.2f} s" + (f" ({note})" if note else ""))

    def _view(self, name: str, instant: str) -> None:
        if self.views and self.observer is not None and instant in self.obj:
            self.result.views[name] = self.observer.render_view(self.obj[instant].translation)

    def _close(self) -> GripReading:
        with self.timer.stage("close") as d:
            try:
                self.robot.set_gripper(0.0, self.grip_force)
            except SimulationError as e:  # the simulated fingers still settling: go on, the
                d.append(f"{e}")  # outcome measures what happened; a driver's fault stops
            st = self._state()
            self._snapshot("closed")
            d.append(f"width {1000 * st.gripper_width:.1f} mm, grip {st.gripper_contact}")
        return GripReading(st.gripper_width, st.gripper_contact)

    def _look(self, target: Detection, first_frame: RGBDFrame) -> tuple[float | None, int]:
        """A fresh frame after the lift: how much of the object still stands where it stood,
        and how many depth points lie between the fingers."""
        with self.timer.stage("frame after lift") as d:
            frame = self.read()
            st = self._state()
            self.frames.set_joints(st.q, st.gripper_width)
            cfg = self.config.sensor_outcome
            top = self.table_top
            bottom = bottom_pixels(
                first_frame,
                target.segment.mask,
                self.frames.get("world", self.frames.camera),
                (top + 0.01, top + 0.5 * self.config.lift_height),
            )
            still = still_there_fraction(first_frame, frame, bottom, cfg.depth_tolerance)
            T_camera_tcp = self.frames.get(self.frames.camera, "tcp")
            between = points_between_fingers(
                frame, T_camera_tcp, st.gripper_width, self.frames.model.gripper
            )
            d.append(
                (
                    "no view of the object's place"
                    if still is None
                    else f"{100 * still:.0f} % still there"
                )
                + f", {between} points between the fingers"
            )
        return still, between

    def _hold(self) -> tuple[GripReading, bool]:
        with self.timer.stage("hold") as d:
            q = self.robot.state().q
            self.robot.execute_trajectory([0.0, self.config.hold_time], [q, q])
            st = self._state()
            self._snapshot("held")
            touching = self.observer.gripper_touches(self.truth_name) if self.observer else False
            d.append(f"width {1000 * st.gripper_width:.1f} mm, grip {st.gripper_contact}")
        return GripReading(st.gripper_width, st.gripper_contact), touching

    def _judge(
        self,
        plan: MotionPlan,
        closed: GripReading,
        held: GripReading,
        still: float | None,
        between: int,
        touching: bool,
    ) -> None:
        cfg = self.config
        K = self.result.frame.intrinsics if self.result.frame is not None else None
        scale = 1.0 if K is None else K.width * K.height / (1280 * 720)
        trace = SensorTrace(
            plan.grasp.width,
            closed,
            held,
            still,
            between,
            max(5, round(cfg.sensor_outcome.min_between_points_hd720 * scale)),
        )
        r = self.result
        r.outcome_sensors = classify_from_sensors(trace, cfg.sensor_outcome)
        if self.observer is not None:
            poses = PoseTrace(dict(self.hand), dict(self.obj), touching)
            r.outcome = classify_outcome(poses, cfg.outcome, lift_height=cfg.lift_height)
        r.status = "executed"
        r.reason = (r.outcome or r.outcome_sensors).reason
