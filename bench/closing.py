"""Closing without turning the object: what the grip force does to light, curved, boxy and
heavy objects, each force on the same trials.

The RG6 in the simulation closes under a position servo whose force is limited to the
commanded grip force, so a lower force is also a slower, softer close. For each object and
each entry of ``--forces`` the same ``experiment objects`` trials run (stable resting poses,
same seeds): a number is a fixed force [N] (60 N, the fixed force before, is the baseline);
``weight`` is the pipeline's default rule, the force that holds the library model's weight
``grip_safety`` times over (``PipelineConfig.grip_force_rule``). The bench reports per entry:
success, smooth, and the object's rotation and translation while the fingers close (median,
p90, max over the executed trials), from the simulator's ground truth.

Writes bench/results/closing.json. Usage:
``python bench/closing.py [--trials 6] [--forces 25,60,120,weight] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
DEFAULT_OBJECTS = "curved,foam_brick,flat_box,puck,can,drill,medicine_box,006_mustard_bottle"


def _library(root: Path, names: list[str]) -> None:
    from mobigrasp.objects import YCB_OBJECTS, ObjectLibrary, thesis_object
    from mobigrasp.objects.primitives import THESIS_OBJECTS
    from mobigrasp.objects.shapes import shape_object
    from mobigrasp.pipeline.library import build_object, ensure_ycb

    lib = ObjectLibrary(root)
    ensure_ycb(lib, [n for n in names if n in YCB_OBJECTS], progress=None)
    for n in names:
        if n not in lib:
            build_object(lib, thesis_object(n) if n in THESIS_OBJECTS else shape_object(n))


def main() -> None:
    from mobigrasp.experiments import ExperimentConfig, run_trial
    from mobigrasp.experiments.objects import object_trial_specs
    from mobigrasp.parallel import run_jobs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=6, help="trials per object and force")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--forces", default="25,60,120,weight", help="fixed grip forces [N], or weight (the rule)"
    )
    ap.add_argument("--objects", default=DEFAULT_OBJECTS)
    ap.add_argument("--library", default=None, help="library folder (default: a temporary one)")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    names = args.objects.split(",")
    forces = args.forces.split(",")

    def setting(f: str) -> dict:
        if f == "weight":
            return {"grip_force_rule": "weight"}
        return {"grip_force_rule": "fixed", "grip_force": float(f)}

    root = Path(args.library or tempfile.mkdtemp(prefix="closing_lib_"))
    _library(root, names)
    specs = object_trial_specs(names, args.trials, args.seed)
    jobs = [(s, str(root), ExperimentConfig(), setting(f)) for f in forces for s in specs]
    t0 = time.perf_counter()
    records = run_jobs(run_trial, jobs, workers=args.workers, desc="trials", progress=True)
    wall = time.perf_counter() - t0
    rows = []
    for k, f in enumerate(forces):
        recs = records[k * len(specs) : (k + 1) * len(specs)]
        for name in [*names, None]:
            rr = [r for r in recs if name is None or r["row"] == name]
            done = [r["outcome"] for r in rr if r.get("outcome") and r["status"] == "executed"]
            done = [o for o in done if np.isfinite(o["slip_rotation_rad"])]
            rot = np.degrees([o["slip_rotation_rad"] for o in done])
            tr = 1000 * np.array([o["slip_translation_m"] for o in done])
            rows.append(
                {
                    "force": f,
                    "object": name or "all",
                    "trials": len(rr),
                    "success": sum(r["label"] != "failure" for r in rr) / len(rr),
                    "smooth": sum(r["label"] == "smooth" for r in rr) / len(rr),
                    "turn_deg_median": float(np.median(rot)) if len(rot) else None,
                    "turn_deg_p90": float(np.percentile(rot, 90)) if len(rot) else None,
                    "turn_deg_max": float(np.max(rot)) if len(rot) else None,
                    "shift_mm_median": float(np.median(tr)) if len(tr) else None,
                }
            )
    print(
        f"{'force':>6s} {'object':18s} {'success':>8s} {'smooth':>7s} {'turn med':>9s} "
        f"{'p90':>6s} {'max':>6s} {'shift med':>10s}"
    )
    for r in rows:
        print(
            f"{r['force']:>6s} {r['object']:18s} {100 * r['success']:7.1f}% "
            f"{100 * r['smooth']:6.1f}% {r['turn_deg_median'] or 0:8.2f}° "
            f"{r['turn_deg_p90'] or 0:5.2f}° {r['turn_deg_max'] or 0:5.2f}° "
            f"{r['shift_mm_median'] or 0:8.2f}mm"
        )
    RESULTS.mkdir(exist_ok=True)
    doc = {
        "seed": args.seed,
        "trials": args.trials,
        "forces": forces,
        "objects": names,
        "wall_s": wall,
        "rows": rows,
    }
    (RESULTS / "closing.json").write_text(json.dumps(doc, indent=1))
    print(f"{len(jobs)} trials in {wall:.0f} s; wrote {RESULTS / 'closing.json'}")


if __name__ == "__main__":
    main()
