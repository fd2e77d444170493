"""``mobigrasp experiment objects``: the thesis' protocol on any objects of the library.

Each trial puts one of the named objects on the table in one of its stable resting poses
(drawn with their probabilities), at a random place and heading, and runs the pipeline on it
(:mod:`mobigrasp.experiments.objects`). Writes ``objects.md``, ``objects.json`` (the summary,
per-object rows with planning times and failure reasons, and every trial) and ``objects.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from mobigrasp.cli.args import positive_int, seed

__all__ = ["add_parser", "run_objects"]


def add_parser(sub: Any) -> None:
    """Add ``objects`` to the ``experiment`` subcommands ``sub``."""
    q = sub.add_parser(
        "objects",
        help="the same protocol on any library objects, each in its stable resting poses",
    )
    q.add_argument(
        "--objects", required=True, help="comma-separated library objects (NAME[,NAME...])"
    )
    q.add_argument("--trials", type=positive_int, default=10, help="trials per object (10)")
    q.add_argument("--seed", type=seed, default=0, help="base seed of the placements")
    q.add_argument("--backend", choices=("local", "ray", "serial"), default="local")
    q.add_argument("--workers", type=positive_int, default=None, help="local processes")
    q.add_argument("--out", default="experiment_out", help="output folder")
    q.add_argument("--library", default=None, help="object library folder")
    q.add_argument("--mode", default="1280x720", help="ZED2 camera mode of the frames")
    q.add_argument(
        "--presets",
        default="default",
        help="comma-separated pipeline presets (default, thesis); default: default",
    )
    q.add_argument(
        "--resting",
        choices=("stable", "upright"),
        default="stable",
        help="stable: a resting pose drawn with its probability (default); upright: as modelled",
    )
    q.add_argument("--json", action="store_true", help="print the summary as JSON")
    q.set_defaults(func=run_objects, experiment_name="objects")


def _say(args: argparse.Namespace, text: str) -> None:
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def run_objects(args: argparse.Namespace) -> int:
    from mobigrasp.errors import ConfigError, LibraryError
    from mobigrasp.experiments import ExperimentConfig, run_trial, write_report
    from mobigrasp.experiments.objects import object_trial_specs, summarise_objects
    from mobigrasp.io import prepare_out_dir
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.parallel import run_jobs
    from mobigrasp.sim.camera import CameraConfig

    names = [o.strip() for o in args.objects.split(",") if o.strip()]
    presets = [p.strip() for p in args.presets.split(",") if p.strip()]
    bad = [p for p in presets if p not in ("default", "thesis")]
    if bad or not presets:
        raise ConfigError(f"unknown preset(s) {bad}; choose from default, thesis")
    specs = object_trial_specs(names, args.trials, args.seed, presets, resting=args.resting)
    lib = ObjectLibrary(args.library)
    missing = [n for n in names if n not in lib]
    if missing:
        raise LibraryError(
            f"object(s) {', '.join(missing)} are not in the library at {lib.root}; it holds "
            f"{', '.join(lib.names()) or 'nothing'} (add one with `mobigrasp objects add-mesh`)"
        )
    no_grasps = [n for n in names if "rg6" not in lib.grippers(n)]
    if no_grasps:
        raise LibraryError(
            f"object(s) {', '.join(no_grasps)} have no rg6 grasps; run `mobigrasp objects "
            f"grasps {' '.join(no_grasps)}`"
        )
    broken = {n: why for n, why in lib.scan().items() if why}
    if broken:  # every trial reads the whole library: refuse before the first one
        raise LibraryError(
            f"{len(broken)} object(s) of the library {lib.root} are broken, so no trial can "
            "run: " + "; ".join(broken.values())
        )
    exp = ExperimentConfig(camera_mode=args.mode)
    CameraConfig(mode=exp.camera_mode)  # refuses an unknown mode before any trial
    out = prepare_out_dir(args.out)
    _say(
        args,
        f"objects: {len(names)} objects x {args.trials} trials x {len(presets)} presets = "
        f"{len(specs)} trials on backend {args.backend}, library {lib.root} "
        f"({len(lib.names())} objects)",
    )
    t0 = time.perf_counter()
    records = run_jobs(
        run_trial,
        [(s, str(lib.root), exp) for s in specs],
        backend=args.backend,
        workers=args.workers,
        desc="trials",
        progress=True,
    )
    wall = time.perf_counter() - t0
    summary = summarise_objects(records, names)
    configs: dict[str, Any] = {}
    for r in records:
        configs.setdefault(r["preset"], r.pop("config", None))
    notes = [
        f"Protocol: one object per trial in a {args.resting} resting pose, position uniform in "
        f"x {exp.region[:2]} m, y {exp.region[2:]} m of the table frame, heading uniform; "
        "otherwise as thesis-table (docs/pipeline.md).",
        f"Library {lib.root} with {len(lib.names())} objects; seed {args.seed} (base), "
        f"{args.trials} trials per object, camera {args.mode}; {len(specs)} trials in "
        f"{wall:.0f} s wall time on backend {args.backend}.",
    ]
    meta = {
        "pipeline_configs": configs,
        "experiment": "objects",
        "objects": names,
        "library_objects": lib.names(),
        "trials_per_object": args.trials,
        "seed": args.seed,
        "backend": args.backend,
        "camera_mode": args.mode,
        "presets": presets,
        "resting": args.resting,
        "wall_s": wall,
        "experiment_config": exp.__dict__,
    }
    files = write_report(
        out,
        "objects",
        summary,
        records,
        names,
        meta,
        title="Grasp experiment in simulation: library objects",
        notes=notes,
    )
    if args.json:
        doc = {"summary": summary, "files": {k: str(v) for k, v in files.items()}, "wall_s": wall}
        print(json.dumps(doc, default=float))
        return 0
    for key, s in summary.items():
        _say(
            args,
            f"{key:7s}: success {100 * s['success_rate']:.1f} %, smooth "
            f"{100 * s['smooth_rate']:.1f} %, planning median {s['planning_s_median'] or 0:.2f} s"
            f" / max {s['planning_s_max'] or 0:.2f} s, safety violations "
            f"{s['joint_limit_violations']}/{s['speed_limit_violations']}/"
            f"{s['robot_table_collisions']}",
        )
        for name in names:
            r = s["rows"][name]
            _say(
                args,
                f"  {name:24s} {r['smooth']:3d} smooth {r['non-smooth']:3d} non-smooth "
                f"{r['failure']:3d} failed of {r['trials']}",
            )
    _say(args, "wrote " + ", ".join(str(v) for v in files.values()))
    return 0
