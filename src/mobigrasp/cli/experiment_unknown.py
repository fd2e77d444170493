"""``mobigrasp experiment unknown``: grasping objects the library does not hold.

Each trial puts a procedural shape of one of ``--families`` (held-out seeds) on the table in a
stable resting pose; the pipeline grasps it as ``unknown`` from its partial cloud, and the same
trial runs again with grasps searched on the shape's complete model at its true pose (the upper
bound), same seed, same run (:mod:`mobigrasp.experiments.unknown`); ``--variants`` adds
``partial_none``, the partial cloud without the mirror completion. Writes ``unknown.md``,
``unknown.json`` (``summary.partial``, ``summary.complete``, per-family rows, every trial)
and ``unknown.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from mobigrasp.cli.args import positive_int, seed

__all__ = ["add_parser", "run_unknown"]


def add_parser(sub: Any) -> None:
    """Add ``unknown`` to the ``experiment`` subcommands ``sub``."""
    from mobigrasp.objects.shapes import SHAPE_FAMILIES

    q = sub.add_parser(
        "unknown",
        help="procedural shapes not in the library, grasped from their partial clouds, beside "
        "the same search on their complete models",
    )
    q.add_argument(
        "--families",
        default=",".join(SHAPE_FAMILIES),
        help=f"comma-separated shape families (default: all: {', '.join(SHAPE_FAMILIES)})",
    )
    q.add_argument("--trials", type=positive_int, default=10, help="trials per family (10)")
    q.add_argument("--seed", type=seed, default=0, help="base seed of shapes and placements")
    q.add_argument("--backend", choices=("local", "ray", "serial"), default="local")
    q.add_argument("--workers", type=positive_int, default=None, help="local processes")
    q.add_argument("--out", default="experiment_out", help="output folder")
    q.add_argument(
        "--library",
        default=None,
        help="identify against this object library first (default: none, every detection is "
        "unknown)",
    )
    q.add_argument("--mode", default="1280x720", help="ZED2 camera mode of the frames")
    q.add_argument(
        "--variants",
        default="partial,complete",
        help="comma-separated grasp sources: partial (the cloud, completed by a mirror "
        "plane), partial_none (the cloud alone), complete (the model at its true pose); "
        "default partial,complete",
    )
    q.add_argument("--json", action="store_true", help="print the summary as JSON")
    q.set_defaults(func=run_unknown, experiment_name="unknown")


def _say(args: argparse.Namespace, text: str) -> None:
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def _trial_job(trial: Any, library: str | None, exp: Any, variants: tuple[str, ...]) -> Any:
    from mobigrasp.experiments.unknown import run_unknown_trial

    return run_unknown_trial(trial, library, exp, variants)


def run_unknown(args: argparse.Namespace) -> int:
    from mobigrasp.errors import ConfigError, LibraryError
    from mobigrasp.experiments import ExperimentConfig, write_report
    from mobigrasp.experiments.unknown import VARIANTS, summarise_unknown, unknown_trials
    from mobigrasp.io import prepare_out_dir
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.parallel import run_jobs
    from mobigrasp.sim.camera import CameraConfig

    families = [f.strip() for f in args.families.split(",") if f.strip()]
    variants = tuple(v.strip() for v in args.variants.split(",") if v.strip())
    bad = [v for v in variants if v not in VARIANTS]
    if bad or not variants:
        raise ConfigError(f"unknown variant(s) {bad}; choose from {', '.join(VARIANTS)}")
    trials = unknown_trials(families, args.trials, args.seed)
    library = None
    if args.library is not None:
        lib = ObjectLibrary(args.library)
        if not lib.root.is_dir():
            raise LibraryError(f"object library {lib.root} does not exist")
        library = str(lib.root)
    exp = ExperimentConfig(camera_mode=args.mode)
    CameraConfig(mode=exp.camera_mode)  # refuses an unknown mode before any trial
    out = prepare_out_dir(args.out)
    _say(
        args,
        f"unknown: {len(families)} families x {args.trials} trials x {len(variants)} variants "
        f"= {len(trials) * len(variants)} runs on backend {args.backend}; identification "
        f"against {library or 'no library'}",
    )
    t0 = time.perf_counter()
    batches = run_jobs(
        _trial_job,
        [(t, library, exp, variants) for t in trials],
        backend=args.backend,
        workers=args.workers,
        desc="trials",
        progress=True,
    )
    wall = time.perf_counter() - t0
    records = [r for batch in batches for r in batch]
    summary = summarise_unknown(records, families)
    notes = [
        "Protocol: one procedural shape per trial (held-out shape seed), in a stable resting "
        f"pose, position uniform in x {exp.region[:2]} m, y {exp.region[2:]} m of the table "
        "frame, heading uniform; the pipeline grasps the largest unknown detection. partial: "
        "grasps from its observed cloud; complete: the complete model's grasps at the true pose.",
        f"Seed {args.seed} (base), {args.trials} trials per family, camera {args.mode}, "
        f"identification against {library or 'no library'}; {len(records)} runs in "
        f"{wall:.0f} s wall time on backend {args.backend}.",
    ]
    meta = {
        "experiment": "unknown",
        "families": families,
        "trials_per_family": args.trials,
        "seed": args.seed,
        "variants": list(variants),
        "library": library,
        "backend": args.backend,
        "camera_mode": args.mode,
        "wall_s": wall,
        "experiment_config": exp.__dict__,
    }
    files = write_report(
        out,
        "unknown",
        summary,
        records,
        families,
        meta,
        title="Grasping unknown objects in simulation: partial cloud vs complete model",
        notes=notes,
    )
    if args.json:
        doc = {"summary": summary, "files": {k: str(v) for k, v in files.items()}, "wall_s": wall}
        print(json.dumps(doc, default=float))
        return 0
    for key, s in summary.items():
        _say(
            args,
            f"{key:8s}: success {100 * s['success_rate']:.1f} %, smooth "
            f"{100 * s['smooth_rate']:.1f} %, no grasp {s['no_grasp']}, search median "
            f"{s['search_s_median'] or 0:.2f} s, safety violations "
            f"{s['joint_limit_violations']}/{s['speed_limit_violations']}/"
            f"{s['robot_table_collisions']}",
        )
        for fam in families:
            r = s["rows"][fam]
            _say(
                args,
                f"  {fam:12s} {r['smooth']:3d} smooth {r['non-smooth']:3d} non-smooth "
                f"{r['failure']:3d} failed of {r['trials']}",
            )
    _say(args, "wrote " + ", ".join(str(v) for v in files.values()))
    return 0
