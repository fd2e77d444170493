"""Grasping unknown objects: the partial cloud's grasps against the complete model's, same run.

Runs ``mobigrasp experiment unknown`` (procedural shapes of every family with held-out seeds,
stable resting poses; each trial once with grasps from the observed partial cloud and once with
the same hand search on the complete model at the true pose, the upper bound) and prints one
JSON line per measurement: success and smooth rates of both, the grasp search's time on the
partial cloud against the complete search (median, and their ratio), per family and overall.
Writes ``bench/results/unknown_grasps.json``.

Usage: ``python bench/unknown_grasps.py [--trials 3] [--seed 0] [--families can,puck]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def _line(**fields: object) -> None:
    print(json.dumps(fields, default=float), flush=True)


def main() -> None:
    from mobigrasp.objects.shapes import SHAPE_FAMILIES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=3, help="trials per family")
    ap.add_argument("--seed", type=int, default=0, help="base seed of shapes and placements")
    ap.add_argument("--families", default=",".join(SHAPE_FAMILIES), help="families to use")
    ap.add_argument("--workers", type=int, default=None, help="local processes")
    ap.add_argument("--out", default="bench_out/unknown_grasps", help="output folder")
    args = ap.parse_args()
    argv = ["experiment", "unknown", "--families", args.families, "--trials", str(args.trials)]
    argv += ["--seed", str(args.seed), "--out", args.out, "--json"]
    if args.workers:
        argv += ["--workers", str(args.workers)]
    print("$ mobigrasp " + " ".join(argv), file=sys.stderr, flush=True)
    done = subprocess.run(
        [sys.executable, "-m", "mobigrasp", *argv], stdout=subprocess.PIPE, text=True, check=False
    )
    if done.returncode != 0:
        raise SystemExit(f"`mobigrasp {' '.join(argv)}` failed ({done.returncode}): {done.stdout}")
    summary = json.loads(done.stdout)["summary"]
    part, comp = summary["partial"], summary["complete"]
    rows = [None, *args.families.split(",")]
    for row in rows:
        p = part if row is None else part["rows"][row]
        c = comp if row is None else comp["rows"][row]
        ratio = (
            p["search_s_median"] / c["search_s_median"]
            if p["search_s_median"] and c["search_s_median"]
            else None
        )
        _line(
            measurement="unknown_grasps",
            family=row or "all",
            trials=p["trials"],
            success_partial=p["success_rate"],
            success_complete=c["success_rate"],
            smooth_partial=p["smooth_rate"],
            smooth_complete=c["smooth_rate"],
            no_grasp_partial=p["no_grasp"],
            search_s_partial_median=p["search_s_median"],
            search_s_complete_median=c["search_s_median"],
            search_time_ratio_partial_over_complete=ratio,
        )
    safety = {
        k: part[k] + comp[k]
        for k in ("joint_limit_violations", "speed_limit_violations", "robot_table_collisions")
    }
    _line(measurement="safety", **safety)
    RESULTS.mkdir(exist_ok=True)
    doc = {"argv": argv, "summary": summary, "safety": safety}
    (RESULTS / "unknown_grasps.json").write_text(json.dumps(doc, indent=1, default=float))
    print(f"wrote {RESULTS / 'unknown_grasps.json'}", file=sys.stderr)


if __name__ == "__main__":
    main()
