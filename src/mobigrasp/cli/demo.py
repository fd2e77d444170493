"""``mobigrasp demo``: the simulated DORA sees the table, localises itself, perceives, chooses,
moves (the base only if needed), grasps one of the thesis' objects and reports every stage.

Writes to ``--out``: ``camera.png`` (the ZED2 view), ``overlay.png`` (masks, identities, posed
model points and the chosen grasp), ``approach.png`` (the hand at the grasp, open),
``held.png`` (the object lifted and held) and ``result.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["register"]

DEMO_OBJECTS = ("bottle", "box", "carton", "medicine_box")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "demo",
        help="the simulated DORA grasps an object, end to end",
        description=" ".join(__doc__.split("\n\n")[0].split()),
    )
    p.add_argument("--object", default="bottle", help="object to grasp (default: bottle)")
    p.add_argument("--seed", type=int, default=0, help="scene seed: object placement, noise")
    p.add_argument(
        "--library",
        default=None,
        help="object library folder (default ./objects or $MOBIGRASP_LIBRARY)",
    )
    p.add_argument("--out", default="demo_out", help="output folder for images and JSON")
    p.add_argument(
        "--preset",
        choices=("default", "thesis"),
        default="default",
        help="pipeline preset: ours (default) or the thesis' recipe",
    )
    p.add_argument(
        "--mode",
        default="1280x720",
        help="ZED2 camera mode: 2208x1242, 1920x1080, 1280x720 (default), 672x376",
    )
    p.add_argument(
        "--explain",
        action="store_true",
        help="print why the chosen grasp won and why the best rejected ones lost",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def _say(args: argparse.Namespace, text: str) -> None:
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline import (
        SimEnvironment,
        ensure_objects,
        load_objects,
        pipeline_preset,
        run_grasp,
    )
    from mobigrasp.pipeline.images import write_demo_images
    from mobigrasp.sim import SceneConfig, SimWorld
    from mobigrasp.sim.camera import CameraConfig

    t_start = time.perf_counter()
    lib = ObjectLibrary(args.library)
    scene_objects = list(DEMO_OBJECTS)
    if args.object not in scene_objects:
        scene_objects.append(args.object)
    ensure_objects(lib, scene_objects, progress=lambda m: _say(args, m))
    models, grasps = load_objects(lib)
    config = pipeline_preset(args.preset)
    scene = SceneConfig(
        seed=args.seed,
        objects=tuple(scene_objects),
        resting="upright",
        camera=CameraConfig(mode=args.mode),
    )
    _say(
        args,
        f"scene: seed {args.seed}, objects {', '.join(scene_objects)} on the table; "
        f"camera {args.mode}; preset {config.name}; target {args.object}",
    )
    t_world = time.perf_counter()
    world = SimWorld(scene, [models[n] for n in scene_objects])
    env = SimEnvironment(world)
    setup_s = time.perf_counter() - t_world

    def progress(rec: Any) -> None:
        _say(args, f"  {rec.name:<30s} {rec.seconds:7.3f} s  {rec.status:<7s} {rec.detail}")

    try:
        result = run_grasp(env, args.object, models, grasps, config, progress=progress, views=True)
        out = Path(args.out)
        files = write_demo_images(result, models, out, env)
    finally:
        env.close()
    total = time.perf_counter() - t_start
    data = result.to_dict()
    data.update(
        {
            "seed": args.seed,
            "camera_mode": args.mode,
            "scene_setup_s": setup_s,
            "total_s": total,
            "files": [str(f) for f in files],
        }
    )
    (out / "result.json").write_text(json.dumps(data, indent=2, default=float))
    if args.json:
        print(json.dumps(data, default=float))
    else:
        o = result.outcome
        _say(
            args,
            f"result: {result.status}"
            + (f", {o.label}" if o and result.status == "executed" else "")
            + f" -- {result.reason}",
        )
        if result.plan:
            p = result.plan
            _say(
                args,
                f"plan: base {p['base_distance_m']:.2f} m / "
                f"{np.degrees(p['base_rotation_rad']):.0f} deg, arm joint travel "
                f"{p['arm_joint_travel_rad']:.2f} rad, energy {p['energy_J']:.0f} J, motion "
                f"{p['duration_s']:.1f} s",
            )
        if args.explain:
            _say(args, "grasp choice:")
            for line in result.explain or ["(no grasp choice was made)"]:
                _say(args, f"  {line}")
        s = result.safety
        _say(
            args,
            f"safety: {s['joint_limit_violations']} joint-limit, "
            f"{s['speed_limit_violations']} speed-limit violations, "
            f"{s['robot_table_collisions']} robot-table contacts",
        )
        _say(args, f"wrote {', '.join(str(f) for f in files)}")
        _say(args, f"total {total:.1f} s (scene setup {setup_s:.1f} s)")
    return 0 if result.status == "executed" else 1
