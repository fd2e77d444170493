"""``mobigrasp perceive``: detect, identify and pose the objects of one RGB-D frame, and the robot.

The frame comes from a folder (``--frame``: color.png, depth.png, camera.json), a ROS 1/2 bag
(``--bag``, topics configurable) or the simulation (``--sim SEED``). Candidates are the objects
of the library (``--library``); in simulation, the scene's objects when the library is empty.
Writes an overlay PNG (masks, posed models, best grasps) and the target's grasps in the camera
frame (the thesis' 14-column rows) under ``--out``. A detection identified as ``unknown`` gets
grasps from its partial cloud (:func:`mobigrasp.grasping.search_partial`), written as
``grasps_unknown_<index>_camera.txt``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from mobigrasp.cli.args import direction, non_negative_int, seed
from mobigrasp.errors import MobigraspError, PerceptionError

__all__ = ["register"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "perceive",
        help="detect, identify and localise objects and the robot",
        description=__doc__.splitlines()[0],
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--frame", type=Path, metavar="DIR", help="frame folder")
    src.add_argument("--bag", type=Path, metavar="FILE", help="ROS 1 (.bag) or ROS 2 bag")
    src.add_argument("--sim", type=seed, metavar="SEED", help="render the simulated scene SEED")
    p.add_argument(
        "--up",
        type=direction,
        metavar="X,Y,Z",
        help="up (against gravity) in the camera's optical frame (x right, y down, z forward), "
        "e.g. from its IMU: the support is then the highest horizontal surface (--sim: known)",
    )
    p.add_argument("--object", metavar="NAME", help="target: the detection identified as NAME")
    p.add_argument("--index", type=non_negative_int, help="target: detection number")
    p.add_argument("--interactive", action="store_true", help="ask which detection is the target")
    p.add_argument(
        "--preset", choices=("default", "thesis"), default="default", help="pose-estimation preset"
    )
    p.add_argument("--library", type=Path, metavar="DIR", help="object library (default ./objects)")
    p.add_argument("--out", type=Path, default=Path("perception_out"), metavar="DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--gripper", default="rg6", help="gripper whose stored grasps to use")
    p.add_argument("--grasps", type=non_negative_int, default=5, help="grasps to draw")
    bag = p.add_argument_group("bag topics")
    bag.add_argument("--color-topic", default="/zed2/zed_node/rgb/image_rect_color")
    bag.add_argument("--depth-topic", default="/zed2/zed_node/depth/depth_registered")
    bag.add_argument("--info-topic", default="/zed2/zed_node/rgb/camera_info")
    bag.add_argument("--cloud-topic", default=None, help="organized PointCloud2 instead of images")
    bag.add_argument("--cloud-frame", choices=("optical", "ros"), default="optical")
    bag.add_argument("--bag-frame", type=non_negative_int, default=0, help="which frame of the bag")
    p.set_defaults(func=_run)


def _library(args: argparse.Namespace) -> tuple[Any, list[Any]]:
    from mobigrasp.objects.library import ObjectLibrary, default_root

    root = args.library or default_root()
    if not Path(root).is_dir():
        if args.library is not None:
            raise MobigraspError(
                f"object library {root} does not exist; build it with "
                "`mobigrasp objects ...` or pass --library"
            )
        return None, []
    lib = ObjectLibrary(root)
    return lib, [lib.load(n) for n in lib.names()]


def _frame(args: argparse.Namespace, models: list[Any]) -> tuple[Any, list[Any], Any]:
    """(frame, candidate models, ground truth or None)."""
    from mobigrasp.perception import BagTopics, frame_from_sim, load_frame, read_bag_frames

    if args.frame is not None:
        return load_frame(args.frame), models, None
    if args.bag is not None:
        topics = BagTopics(
            args.color_topic, args.depth_topic, args.info_topic, args.cloud_topic, args.cloud_frame
        )
        frames = read_bag_frames(args.bag, topics, max_frames=args.bag_frame + 1)
        if args.bag_frame >= len(frames):
            raise PerceptionError(
                f"the bag holds {len(frames)} frames; --bag-frame {args.bag_frame} does not exist"
            )
        return frames[args.bag_frame], models, None
    try:
        from mobigrasp.sim import SceneConfig, SimWorld
    except ImportError as e:  # pragma: no cover - the simulation ships with mobigrasp
        raise MobigraspError(f"--sim is not wired: the simulation cannot be imported ({e})") from e
    with SimWorld(SceneConfig(seed=args.sim), library=args.library) as world:
        sf = world.render()
        scene_models = list(world.objects.values())
    frame = frame_from_sim(sf.rgb, sf.depth, sf.intrinsics.K, frame="camera", timestamp=sf.time)
    names = {m.name for m in models}
    return frame, models + [m for m in scene_models if m.name not in names], sf


def _robot_pose(frame: Any) -> tuple[Any, str]:
    from mobigrasp.errors import LocalizationError
    from mobigrasp.localization import TagLayout, localize
    from mobigrasp.robot.specs import DoraSpec

    try:
        pose = localize(frame, TagLayout.from_specs(DoraSpec().tags))
    except LocalizationError as e:
        return None, str(e)
    return pose, f"tags {list(pose.tag_ids)}, {pose.reprojection_px:.2f} px RMS"


def _run(args: argparse.Namespace) -> int:
    from mobigrasp.io import prepare_out_dir, write_table
    from mobigrasp.perception import (
        TabletopSegmenter,
        choose_target,
        detect_objects,
        draw_overlay,
        grasp_matrix,
        grasps_in_camera,
        pose_preset,
    )

    prepare_out_dir(args.out)
    lib, models = _library(args)
    frame, models, truth = _frame(args, models)
    up = args.up
    if up is None and truth is not None:  # the simulated camera's up is known
        up = truth.T_camera_world.matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
    segmenter = TabletopSegmenter(up=None if up is None else np.asarray(up, dtype=float))
    dets = detect_objects(frame, models, segmenter=segmenter, pose_config=pose_preset(args.preset))
    robot, robot_why = _robot_pose(frame)
    segs = [d.segment for d in dets]
    target = None
    if dets and (args.object or args.index is not None or args.interactive or len(dets) == 1):
        target = choose_target(
            segs,
            name=args.object,
            index=args.index,
            interactive=args.interactive,
            frame=frame,
            overlay_path=args.out / "detections.png",
        )
    grasp_rows = None
    grasp_note = "no target"
    posed: list[Any] = []
    for d in dets:
        est = d.estimate
        model = next((m for m in models if m.name == d.label), None)
        if est is None or model is None or est.T_camera_object is None:
            posed.append(None)
            continue
        posed.append(est.T_camera_object.transform_points(np.asarray(model.points)[::4]))
    draw_T: list[Any] = []
    widths: list[float] = []
    unknown = _unknown_grasps(dets, args.out)
    if target is not None:
        t = dets[target]
        if target in unknown:
            u = unknown[target]
            grasp_note = (
                f"{u['grasps']} grasps from the partial cloud written to {u['file']}"
                if u.get("file")
                else f"no grasps from the partial cloud: {u['reason']}"
            )
            draw_T = list(u.get("_poses", [])[: args.grasps])
            widths = list(u.get("_widths", [])[: args.grasps])
        elif t.estimate is None:
            grasp_note = f"target {target} ({t.label}) has no accepted pose"
        elif lib is None or t.label not in lib:
            grasp_note = f"no stored grasps for {t.label} (not in the library)"
        else:
            try:
                gs = lib.load_grasps(t.label, args.gripper).of_object(t.label)
            except MobigraspError as e:
                gs, grasp_note = None, str(e)
            if gs is not None:
                gc = grasps_in_camera(gs, t.estimate).sorted()
                grasp_rows = grasp_matrix(gc)
                path = args.out / f"grasps_{t.label}_camera.txt"
                write_table(path, grasp_rows)
                grasp_note = f"{len(gc)} grasps written to {path}"
                draw_T = list(gc.poses[: args.grasps])
                widths = list(gc.widths[: args.grasps])
    overlay = args.out / "overlay.png"
    draw_overlay(frame, segs, overlay, model_points=posed, grasps=draw_T, grasp_width=widths)
    out: dict[str, Any] = {
        "detections": [
            {
                "index": i,
                "label": d.label,
                "score": d.score,
                "bbox": list(d.segment.bbox),
                "pose": None
                if d.estimate is None or d.estimate.T_camera_object is None
                else d.estimate.T_camera_object.matrix.tolist(),
                "accepted": bool(d.estimate is not None and d.estimate.accepted),
                "fitness": None if d.estimate is None else d.estimate.fitness,
                "rmse": None if d.estimate is None else d.estimate.rmse,
                "reason": d.estimate.reason
                if d.estimate is not None
                else "; ".join(f"{k}: {v}" for k, v in d.identification.reasons.items()),
                **(
                    {}
                    if i not in unknown
                    else {
                        "unknown_grasps": {
                            k: v for k, v in unknown[i].items() if not k.startswith("_")
                        }
                    }
                ),
            }
            for i, d in enumerate(dets)
        ],
        "target": target,
        "robot_pose": None if robot is None else robot.T_camera_base.matrix.tolist(),
        "robot_pose_reason": robot_why,
        "grasps": grasp_note,
        "overlay": str(overlay),
    }
    if truth is not None and truth.T_camera_base is not None:
        out["robot_pose_truth"] = truth.T_camera_base.matrix.tolist()
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{len(dets)} detection(s) in a {frame.intrinsics.width}x{frame.intrinsics.height} frame")
    for det in out["detections"]:
        t_txt = (
            ""
            if det["pose"] is None
            else " at [" + ", ".join(f"{v:.3f}" for v in np.asarray(det["pose"])[:3, 3]) + "] m"
        )
        mark = " <- target" if det["index"] == target else ""
        print(
            f"  [{det['index']}] {det['label']} (score {det['score']:.2f}){t_txt}: "
            f"{det['reason']}{mark}"
        )
        u = det.get("unknown_grasps")
        if u is not None:
            print(
                f"      {u['grasps']} grasps from the partial cloud"
                + (f" ({u['seconds']:.2f} s): {u['file']}" if u.get("file") else f": {u['reason']}")
            )
    if robot is None:
        print(f"robot: not localised ({robot_why})")
    else:
        print(
            f"robot base at [{', '.join(f'{v:.3f}' for v in robot.T_camera_base.translation)}] m "
            f"in the camera frame ({robot_why})"
        )
    print(f"grasps: {grasp_note}")
    print(f"overlay: {overlay}")
    return 0


def _unknown_grasps(dets: list[Any], out: Path) -> dict[int, dict[str, Any]]:
    """Grasps from the partial cloud of every detection identified as ``unknown``, written as
    ``grasps_unknown_<index>_camera.txt``: per index ``grasps`` (count) and ``file`` and
    ``seconds``, or ``reason``; ``_poses`` and ``_widths`` for the overlay."""
    from mobigrasp.grasping import search_partial
    from mobigrasp.io import write_table
    from mobigrasp.perception import grasp_matrix

    found: dict[int, dict[str, Any]] = {}
    for i, d in enumerate(dets):
        if d.label != "unknown":
            continue
        plane = d.segment.plane
        if plane is None or len(d.points) == 0:
            found[i] = {"grasps": 0, "reason": "no cloud or no support plane"}
            continue
        try:
            res = search_partial(d.points, (plane.n, plane.offset), frame="camera")
        except MobigraspError as e:
            found[i] = {"grasps": 0, "reason": str(e)}
            continue
        path = out / f"grasps_unknown_{i}_camera.txt"
        write_table(path, grasp_matrix(res.grasps))
        found[i] = {
            "grasps": len(res.grasps),
            "file": str(path),
            "seconds": res.seconds,
            "_poses": list(res.grasps.poses),
            "_widths": list(res.grasps.widths),
        }
    return found
