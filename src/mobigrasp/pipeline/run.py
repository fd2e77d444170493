"""The online pipeline end to end: see, localise, perceive, choose, move, grasp, classify.

:func:`run_grasp` composes the stages of :mod:`mobigrasp.pipeline.stages` against a
:class:`~mobigrasp.pipeline.sim_env.SimEnvironment` (the fixed camera, the robot through the
``Robot`` protocol, the table, and for evaluation the ground truth). Every stage is timed. When
localisation or pose estimation is rejected, or the target is unknown, the robot does not move
and the result says why (``status = "stopped"``).

Execution: open to the object's width plus clearance; joint move to the pre-grasp (back along
the approach, planned around the target's model at its estimated pose); straight-line approach
(the hand placed so that the fingertips meet the grasp at the commanded opening: the TCP comes
from the RG6 width curve, or the preset's constant offset); close with the grip force; lift;
hold; retreat. The base moves first only when no grasp is reachable from where it stands; it
then localises again and re-plans the arm. The grasps of a symmetric object are tried in every
pose its symmetry makes equivalent to the estimate.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from mobigrasp.errors import MobigraspError, PlanningError
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import PoseEstimate, RGBDFrame, grasps_in_camera
from mobigrasp.pipeline.config import PipelineConfig
from mobigrasp.pipeline.frames import RunFrames
from mobigrasp.pipeline.outcome import PoseTrace, classify_outcome, failed_before_lift
from mobigrasp.pipeline.result import GraspResult, StageTimer
from mobigrasp.pipeline.sim_env import SimEnvironment
from mobigrasp.pipeline.stages import (
    Detection,
    PipelineStop,
    crop_workspace,
    detect_objects,
    estimate_target_pose,
    localize_robot,
    placement_config,
    planning_model_for,
    pose_configs,
    select_target,
)
from mobigrasp.planning import MotionPlan, explain_lines, plan_motion

__all__ = ["run_grasp"]


def _execution_pieces(plan: MotionPlan) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(times from 0, q) of the pieces executed one by one: ``retract`` (the hand rising with
    its current opening, when planning needed a via point), ``approach`` (the transfer to the
    pre-grasp and the straight approach, hand open), ``lift`` and ``retreat``."""
    t, q, s = plan.arm.times, plan.arm.q, plan.arm_pieces
    first = s.get("to_via", 0) if "retract" in s else 0
    cuts = {
        "retract": (0, first),
        "approach": (first, s["lift"]),
        "lift": (s["lift"], s["retreat"]),
        "retreat": (s["retreat"], len(t) - 1),
    }
    out = {}
    for name, (a, b) in cuts.items():
        if b > a:
            out[name] = (t[a : b + 1] - t[a], q[a : b + 1])
    return out


def _unsafe_notes(plan: MotionPlan) -> list[str]:
    """Planning's notes that say the plan collides somewhere (an unchecked transfer)."""
    return [n for n in plan.notes if "collide" in n]


def _refuse_unsafe(plan: MotionPlan) -> None:
    """PipelineStop when planning could not make the transfer to the pre-grasp collision-free."""
    bad = _unsafe_notes(plan)
    if bad:
        raise PipelineStop(
            "arm motion",
            f"the planned arm motion is not collision-free: {bad[0]}; the arm does not move",
        )


def run_grasp(
    env: SimEnvironment,
    target: str,
    models: Mapping[str, ObjectModel],
    grasps: Mapping[str, GraspSet],
    config: PipelineConfig,
    *,
    progress: Any = None,
    views: bool = False,
) -> GraspResult:
    """Grasp object ``target`` with the pipeline ``config`` in the cell ``env``.

    Args:
        models: the object library's models by name (identification candidates).
        grasps: stored grasps by object name (object frame, the gripper's).
        progress: optional callable receiving each :class:`StageRecord` as it completes.
        views: render approach and held-object views into ``result.views``.
    """
    result = GraspResult("stopped", "", target, config.name)
    timer = StageTimer(result, progress)
    env.reset_counts()
    try:
        _run(env, target, models, grasps, config, result, timer, views)
    except PipelineStop as e:
        result.status, result.reason = "stopped", str(e)
    except MobigraspError as e:
        result.status, result.reason = "failed", f"{type(e).__name__}: {e}"
        if result.outcome is None:
            result.outcome = failed_before_lift(result.reason)
    result.safety = env.counts.to_dict()
    return result


def _perceive(
    env: SimEnvironment,
    target: str,
    models: Mapping[str, ObjectModel],
    config: PipelineConfig,
    result: GraspResult,
    timer: StageTimer,
    frames: RunFrames,
) -> tuple[Detection, PoseEstimate, RGBDFrame]:
    id_cfg, pose_cfg = pose_configs(config)
    with timer.stage("frame") as d:
        frame = env.read()
        result.frame = frame
        d.append(f"{frame.intrinsics.width}x{frame.intrinsics.height}")
    with timer.stage("workspace crop"):
        cropped = crop_workspace(
            frame,
            frames.get("camera", "world"),
            env.table,
            margin=config.workspace_margin,
            height=config.workspace_height,
        )
    with timer.stage("segmentation + identification") as d:
        masks = env.true_masks() if config.segmentation == "ground_truth" else None
        dets = detect_objects(
            cropped,
            list(models.values()),
            pose_config=id_cfg,
            masks=masks,
            min_area_hd720=config.min_segment_area,
        )
        result.detection_list = dets
        result.detections = [(x.label, x.identity.score) for x in dets]
        d.append(", ".join(f"{lab} {s:.2f}" for lab, s in result.detections) or "nothing")
    with timer.stage("target") as d:
        det = select_target(dets, target, sorted(models))
        d.append(f"{det.label}: {len(det.points)} points")
    with timer.stage("pose") as d:
        est = estimate_target_pose(models[target], det, cropped, pose_cfg, id_cfg)
        result.pose = est
        d.append(f"{est.method}: fitness {est.fitness:.2f}, rmse {1000 * est.rmse:.1f} mm")
    assert est.T_camera_object is not None
    frames.set_object(est.T_camera_object.renamed("camera", target))
    return det, est, frame


def _localize(
    env: SimEnvironment,
    frame: RGBDFrame,
    config: PipelineConfig,
    timer: StageTimer,
    frames: RunFrames,
) -> None:
    with timer.stage("localization") as d:
        pose = localize_robot(frame, config.localization, env.T_camera_base_true, env.world.dora)
        x, y, yaw = frames.set_base_from_tags(pose.T_camera_base)
        st = env.robot.state()
        frames.set_joints(st.q, st.gripper_width)
        d.append(
            f"tags {list(pose.tag_ids)}, {pose.reprojection_px:.2f} px; base ({x:.3f}, "
            f"{y:.3f}, {np.degrees(yaw):.1f} deg)"
        )


def _plan(
    env: SimEnvironment,
    target: str,
    grasps_cam: GraspSet,
    obstacles_cam: np.ndarray,
    target_cam: np.ndarray,
    config: PipelineConfig,
    timer: StageTimer,
    frames: RunFrames,
    result: GraspResult,
) -> MotionPlan:
    model = frames.model
    with timer.stage("grasps to world/base") as d:
        g_world = frames.grasps_in(grasps_cam, "world")
        obstacles = frames.points_in(obstacles_cam, "camera", "world")
        target_world = frames.points_in(target_cam, "camera", "world")
        d.append(f"{len(g_world)} grasps, {len(obstacles)} obstacle points")
    with timer.stage("grasp choice + base placement") as d:
        st = env.robot.state()
        index = np.arange(len(g_world))  # rows of g_world still in the running
        dropped: list[int] = []
        while True:
            try:
                plan = plan_motion(
                    g_world.subset(index),
                    model,
                    frames.base_pose,
                    st.q,
                    env.table,
                    obstacles,
                    target_world=target_world,
                    width_current=st.gripper_width,
                    config=placement_config(config),
                )
            except PlanningError as e:
                raise PipelineStop(
                    "grasp choice", f"no feasible grasp and motion: {e}; the robot does not move"
                ) from e
            chosen = int(index[plan.grasp.index])
            if not _unsafe_notes(plan) or len(dropped) >= config.max_replans:
                break
            # planning found no collision-free transfer to this grasp's pre-grasp: next grasp
            dropped.append(chosen)
            index = index[index != chosen]
            if len(index) == 0:
                break
        result.explain = explain_lines(plan.grasp.records, top=3)
        d.append(
            f"grasp #{chosen} ({plan.grasp.rule}), base {plan.base_distance:.2f} m, arm "
            f"{plan.arm_joint_travel:.2f} rad"
            + (f"; dropped {dropped} (no collision-free transfer)" if dropped else "")
        )
    return plan


def _run(
    env: SimEnvironment,
    target: str,
    models: Mapping[str, ObjectModel],
    grasps: Mapping[str, GraspSet],
    config: PipelineConfig,
    result: GraspResult,
    timer: StageTimer,
    views: bool,
) -> None:
    frames = RunFrames(env.T_world_camera, planning_model_for(config))
    result.frames = frames
    det, est, frame = _perceive(env, target, models, config, result, timer, frames)
    if target not in grasps or len(grasps[target]) == 0:
        raise PipelineStop(
            "grasps",
            f"the library holds no grasps of {target!r} for the gripper; run "
            f"`mobigrasp objects grasps {target}`",
        )
    with timer.stage("grasps to camera") as d:
        # the estimate holds only up to the object's symmetry: grasps of every equivalent pose
        g_cam = grasps_in_camera(grasps[target], est, models[target].symmetry)
        d.append(f"{len(g_cam)} grasps")
    _localize(env, frame, config, timer, frames)
    others = [x.points for x in result.detection_list if x is not det]
    obstacles_cam = np.concatenate(others) if others else np.zeros((0, 3))
    # the target's model at its estimated pose: the arm's transfer must not sweep through it
    assert est.T_camera_object is not None  # accepted estimates carry a pose (_perceive)
    T_co = est.T_camera_object.matrix
    target_cam = np.asarray(models[target].points) @ T_co[:3, :3].T + T_co[:3, 3]
    plan = _plan(env, target, g_cam, obstacles_cam, target_cam, config, timer, frames, result)
    robot = env.robot
    base = {
        "base_distance_m": 0.0,
        "base_rotation_rad": 0.0,
        "energy_base_J": 0.0,
        "base_duration_s": 0.0,
    }
    while plan.base_path.segments:
        if result.base_moves >= config.max_base_moves:
            raise PipelineStop(
                "base motion",
                f"the base moved {result.base_moves} times and "
                "still no grasp is reachable from where it stands",
            )
        with timer.stage("base motion") as d:
            _drive(robot, frames, plan, config)
            result.base_moves += 1
            base["base_distance_m"] += plan.base_distance
            base["base_rotation_rad"] += plan.base_rotation
            base["energy_base_J"] += plan.energy_base
            base["base_duration_s"] += plan.base_path.duration
            d.append(
                f"to ({plan.base_goal[0]:.2f}, {plan.base_goal[1]:.2f}, "
                f"{np.degrees(plan.base_goal[2]):.0f} deg), {plan.base_distance:.2f} m"
            )
        with timer.stage("frame") as d:
            frame = env.read()
        _localize(env, frame, config, timer, frames)
        plan = _plan(env, target, g_cam, obstacles_cam, target_cam, config, timer, frames, result)
    _refuse_unsafe(plan)
    result.plan = {**plan.summary(), **base, "base_moves": result.base_moves}
    result.plan["energy_J"] = result.plan["energy_arm_J"] + base["energy_base_J"]
    result.plan["duration_s"] = plan.arm.duration + base["base_duration_s"]
    T_cb = frames.get("camera", "base").matrix
    result.chosen_grasp = T_cb @ plan.grasp.T_base_grasp
    result.chosen_width = plan.grasp.width
    _execute(env, target, plan, config, timer, result, views)


def _drive(robot: Any, frames: RunFrames, plan: MotionPlan, config: PipelineConfig) -> None:
    """Follow the base path's waypoints, each expressed relative to the localised base and
    commanded in the robot's own odometry frame."""
    from mobigrasp.robot.protocol import planar_pose_matrix

    T_world_est = frames.get("world", "base").matrix
    st = robot.state()
    T_odom_now = planar_pose_matrix(float(st.base_xy[0]), float(st.base_xy[1]), st.base_yaw)
    for wp in plan.base_path.waypoints[1:]:
        T_delta = np.linalg.solve(T_world_est, planar_pose_matrix(*wp))
        T_goal = T_odom_now @ T_delta
        yaw = float(np.arctan2(T_goal[1, 0], T_goal[0, 0]))
        robot.go_to_pose(
            float(T_goal[0, 3]), float(T_goal[1, 3]), yaw, tolerance=config.base_tolerance
        )


def _snapshot(env: SimEnvironment, target: str) -> tuple[Any, Any]:
    return env.T_world_hand(), env.T_world_object(target)


def _follow(robot: Any, times: Any, q: Any) -> None:
    """Play a planned joint trajectory from where the arm really is.

    Contact (closing on a heavy object) or a controller still settling can leave the arm a few
    hundredths of a radian off the planned start, which the robot rightly refuses. The arm is
    first brought to the planned start by a slow straight joint move (<= 0.25 rad/s, far below
    every UR10 limit), then the trajectory is played as planned.
    """
    q = np.asarray(q, dtype=float)
    q_now = np.asarray(robot.state().q, dtype=float)
    gap = float(np.max(np.abs(q[0] - q_now)))
    if gap > 1e-3:
        robot.execute_trajectory([0.0, max(0.3, 4.0 * gap)], [q_now, q[0]])
    robot.execute_trajectory(times, q)


def _execute(
    env: SimEnvironment,
    target: str,
    plan: MotionPlan,
    config: PipelineConfig,
    timer: StageTimer,
    result: GraspResult,
    views: bool,
) -> None:
    robot = env.robot
    pieces = _execution_pieces(plan)
    hand: dict[str, Any] = {}
    obj: dict[str, Any] = {}
    if "retract" in pieces:
        with timer.stage("retract") as d:
            _follow(robot, *pieces["retract"])
            d.append(f"{pieces['retract'][0][-1]:.2f} s (via point above the pre-grasp)")
    with timer.stage("open") as d:
        robot.set_gripper(plan.grasp.width_open, config.grip_force)
        d.append(f"{1000 * plan.grasp.width_open:.0f} mm")
    with timer.stage("approach") as d:
        _follow(robot, *pieces["approach"])
        hand["open"], obj["open"] = _snapshot(env, target)
        d.append(f"{pieces['approach'][0][-1]:.2f} s")
    if views:
        result.views["approach"] = env.render_view(obj["open"].translation)
    with timer.stage("close") as d:
        try:
            robot.set_gripper(0.0, config.grip_force)
        except MobigraspError as e:  # still moving: go on, the outcome measures what happened
            d.append(f"{e}")
        st = robot.state()
        hand["closed"], obj["closed"] = _snapshot(env, target)
        d.append(f"width {1000 * st.gripper_width:.1f} mm, contact {st.gripper_contact}")
    with timer.stage("lift") as d:
        if "lift" in pieces:
            _follow(robot, *pieces["lift"])
        hand["lifted"], obj["lifted"] = _snapshot(env, target)
    with timer.stage("hold") as d:
        q = robot.state().q
        robot.execute_trajectory([0.0, config.hold_time], [q, q])
        hand["held"], obj["held"] = _snapshot(env, target)
        touching = env.gripper_touches(target)
    if views:
        result.views["held"] = env.render_view(obj["held"].translation)
    result.outcome = classify_outcome(PoseTrace(hand, obj, touching), config.outcome)
    result.status, result.reason = "executed", result.outcome.reason
    with timer.stage("retreat"):
        if "retreat" in pieces:
            _follow(robot, *pieces["retreat"])
