"""The fetch experiment: our whole-body pipeline beside the fixed stand-off baseline.

Both variants run :mod:`mobigrasp.experiments.fetch` on the same seeds (same start 1-3 m from
the 1.6 x 0.8 m table, same target placement, same sensor noise), in the same run. Per variant:
success and smooth rates, mean robot time [s], base distance [m] and energy [J] (arm + base,
measured in the simulation), base moves and the safety counts; then the ratios ours / baseline,
over all trials and over the trials both variants succeeded in (paired).

Prints one JSON line per measurement and writes them to bench/results/fetch.json, the full
records to bench/results/fetch_trials.json.
Usage: ``.venv/bin/python bench/fetch.py [--trials 20] [--seed 0] [--backend local]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from mobigrasp.experiments.fetch import (
    FetchConfig,
    fetch_trials,
    run_fetch_trial,
    summarise_fetch,
)
from mobigrasp.objects import ObjectLibrary
from mobigrasp.parallel import run_jobs
from mobigrasp.pipeline import ensure_objects

RESULTS = Path(__file__).resolve().parent / "results"
FIGURES = ("time_s", "base_distance_m", "energy_J", "energy_arm_J", "energy_base_J")


def _emit(rows: list[dict[str, Any]], row: dict[str, Any]) -> None:
    rows.append(row)
    print(json.dumps(row, default=float), flush=True)


def _paired(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Means of each figure over the trials both variants grasped, and their ratios."""
    by = {(r["trial"], r["variant"]): r for r in records}
    both = [
        k
        for k in sorted({r["trial"] for r in records})
        if all(
            by.get((k, v), {}).get("label", "failure") != "failure" for v in ("ours", "baseline")
        )
    ]
    out: dict[str, Any] = {"measurement": "paired_successes", "trials": len(both)}
    for f in FIGURES:
        ours = [by[(k, "ours")]["measured"][f] for k in both]
        base = [by[(k, "baseline")]["measured"][f] for k in both]
        out[f"ours_{f}"] = float(np.mean(ours)) if both else None
        out[f"baseline_{f}"] = float(np.mean(base)) if both else None
        out[f"ratio_{f}"] = float(np.mean(ours) / np.mean(base)) if both and np.mean(base) else None
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20, help="trials per variant")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--library", default=None)
    ap.add_argument("--backend", default="local", choices=("local", "serial", "ray"))
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    config = FetchConfig()
    lib = ObjectLibrary(args.library)
    ensure_objects(lib, list(config.objects))
    specs = fetch_trials(args.trials, args.seed, config)
    t0 = time.perf_counter()
    records = run_jobs(
        run_fetch_trial,
        [(s, str(lib.root), config) for s in specs],
        backend=args.backend,
        workers=args.workers,
        desc="trials",
    )
    wall = time.perf_counter() - t0
    for r in records:
        r.pop("pipeline_config", None)
    rows: list[dict[str, Any]] = []
    env = {
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "trials_per_variant": args.trials,
        "seed": args.seed,
        "seeds": sorted({s.seed for s in specs}),
        "runs": len(records),
        "wall_s": wall,
        "backend": args.backend,
        "camera_mode": config.camera_mode,
    }
    _emit(rows, {"measurement": "environment", **env})
    summary = summarise_fetch(records)
    for key, s in summary.items():
        _emit(rows, {"measurement": "variant", "variant": key, **s})
    ours, base = summary["ours"], summary["baseline"]
    ratios = {"measurement": "ours_over_baseline"}
    for f in ("mean_time_s", "mean_base_distance_m", "mean_energy_J", "success_rate"):
        ratios[f] = ours[f] / base[f] if base[f] else None
    _emit(rows, ratios)
    _emit(rows, _paired(records))
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "fetch.json").write_text(json.dumps(rows, indent=2, default=float))
    (RESULTS / "fetch_trials.json").write_text(json.dumps(records, default=float))


if __name__ == "__main__":
    main()
