"""``mobigrasp experiment fetch``: DORA drives 1-3 m to a table and grasps, beside a baseline.

Each trial starts DORA 1-3 m in front of a 1.6 x 0.8 m table at a random heading, with one
target anywhere on the table; our whole-body pipeline and the fixed stand-off baseline run on
the same seeds (:mod:`mobigrasp.experiments.fetch`). Writes ``fetch.json`` (config, seeds,
summary, every trial) and ``fetch.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from mobigrasp.cli.args import positive_int, seed

__all__ = ["add_parser", "run_fetch"]


def add_parser(sub: Any) -> None:
    """Add ``fetch`` to the ``experiment`` subcommands ``sub``."""
    q = sub.add_parser(
        "fetch",
        help="DORA starts 1-3 m from the table and drives to grasp; ours beside a fixed "
        "stand-off baseline",
    )
    q.add_argument("--trials", type=positive_int, default=10, help="trials per variant (10)")
    q.add_argument("--seed", type=seed, default=0, help="base seed of the trials")
    q.add_argument(
        "--objects",
        default="bottle,carton",
        help="comma-separated library objects, one drawn per trial (default bottle,carton)",
    )
    q.add_argument(
        "--variants", default="ours,baseline", help="comma-separated: ours, baseline (both)"
    )
    q.add_argument("--backend", choices=("local", "ray", "serial"), default="local")
    q.add_argument("--workers", type=positive_int, default=None, help="local processes")
    q.add_argument("--out", default="experiment_out", help="output folder")
    q.add_argument("--library", default=None, help="object library folder")
    q.add_argument("--mode", default=None, help="ZED2 camera mode (default 2208x1242)")
    q.add_argument("--json", action="store_true", help="print the summary as JSON")
    q.set_defaults(func=run_fetch, experiment_name="fetch")


def _say(args: argparse.Namespace, text: str) -> None:
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def _markdown(summary: dict[str, Any], meta: dict[str, Any]) -> str:
    rows = [
        "| variant | trials | success | smooth | time [s] | base distance [m] | energy [J] "
        "(arm + base) | base moves | violations |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for key, s in summary.items():
        rows.append(
            f"| {key} | {s['trials']} | {100 * s['success_rate']:.1f} % | "
            f"{100 * s['smooth_rate']:.1f} % | {s['mean_time_s']:.1f} | "
            f"{s['mean_base_distance_m']:.2f} | {s['mean_energy_J']:.0f} "
            f"({s['mean_energy_arm_J']:.0f} + {s['mean_energy_base_J']:.0f}) | "
            f"{s['mean_base_moves']:.2f} | {s['violations_total']} |"
        )
    return (
        "# Fetch experiment in simulation\n\n"
        + "\n".join(rows)
        + f"\n\nSeed {meta['seed']}, {meta['trials']} trials per variant, objects "
        f"{', '.join(meta['fetch_config']['objects'])}, backend {meta['backend']}, "
        f"{meta['wall_s']:.0f} s wall time. Means over all trials (a failed trial counts "
        "with what it did).\n"
    )


def run_fetch(args: argparse.Namespace) -> int:
    import dataclasses

    from mobigrasp.errors import ConfigError, LibraryError
    from mobigrasp.experiments.fetch import (
        FetchConfig,
        fetch_trials,
        run_fetch_trial,
        summarise_fetch,
    )
    from mobigrasp.io import prepare_out_dir, write_json, write_text
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.parallel import run_jobs
    from mobigrasp.pipeline.library import ensure_objects
    from mobigrasp.sim.camera import CameraConfig

    objects = tuple(o.strip() for o in args.objects.split(",") if o.strip())
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    fields: dict[str, Any] = {"objects": objects}
    if args.mode is not None:
        CameraConfig(mode=args.mode)  # refuses an unknown mode before any trial
        fields["camera_mode"] = args.mode
    if len(set(variants)) != len(variants):
        raise ConfigError(f"--variants {args.variants}: a variant is given twice")
    config = FetchConfig(**fields)
    specs = fetch_trials(args.trials, args.seed, config, variants)
    lib = ObjectLibrary(args.library)
    ensure_objects(lib, list(objects), progress=lambda m: _say(args, m))
    broken = {n: why for n, why in lib.scan().items() if why}
    if broken:
        raise LibraryError(
            f"{len(broken)} object(s) of the library {lib.root} are broken, so no trial can "
            "run: " + "; ".join(broken.values())
        )
    out = prepare_out_dir(args.out)
    _say(
        args,
        f"fetch: {args.trials} trials x {len(variants)} variants = {len(specs)} runs on "
        f"backend {args.backend}",
    )
    t0 = time.perf_counter()
    records = run_jobs(
        run_fetch_trial,
        [(s, str(lib.root), config) for s in specs],
        backend=args.backend,
        workers=args.workers,
        desc="trials",
        progress=True,
    )
    wall = time.perf_counter() - t0
    summary = summarise_fetch(records)
    pipeline_config = records[0].get("pipeline_config") if records else None
    for r in records:
        r.pop("pipeline_config", None)
    meta = {
        "experiment": "fetch",
        "trials": args.trials,
        "seed": args.seed,
        "seeds": sorted({r["seed"] for r in records}),
        "variants": variants,
        "backend": args.backend,
        "wall_s": wall,
        "fetch_config": dataclasses.asdict(config),
        "pipeline_config": pipeline_config,
    }
    doc = {"summary": summary, "meta": meta, "trials": records}
    write_json(out / "fetch.json", doc)
    write_text(out / "fetch.md", _markdown(summary, meta))
    files = {"json": str(out / "fetch.json"), "markdown": str(out / "fetch.md")}
    if args.json:
        print(json.dumps({"summary": summary, "meta": meta, "files": files}, default=float))
        return 0
    for key, s in summary.items():
        _say(
            args,
            f"{key:8s}: success {100 * s['success_rate']:5.1f} %, time {s['mean_time_s']:.1f} s, "
            f"base {s['mean_base_distance_m']:.2f} m, energy {s['mean_energy_J']:.0f} J, "
            f"violations {s['violations_total']}",
        )
    _say(args, f"wrote {files['json']}, {files['markdown']}; {len(specs)} runs in {wall:.1f} s")
    return 0
