"""Physics grasp validation: throughput and agreement with the analytic grasp quality.

Measurements (one JSON line each, also written to bench/results/validation.jsonl):

1. ``trials_per_minute`` (best of 3 round-robin repeats) of the full protocol (approach, close,
   lift, 3 s shake) on the same grasps and seeds as two baselines run in the same process: the
   protocol without the shake, and the full protocol with MuJoCo's pyramidal friction cone.
   ``outcome_agreement`` says how often the pyramidal cone gives the same trial outcome as the
   elliptic one.
2. ``quality_vs_success``: on a few primitives, grasps from ``generate_grasps`` plus perturbed
   copies of them (shifted 0-3 cm, tilted 0-25 deg), all scored by the analytic evaluator
   (``evaluate_hands``: 0 for hands that fail its checks) and validated in physics. Reports
   the AUC of quality predicting physics success (success rate >= 0.5) and Spearman's rank
   correlation of quality and success rate, against the AUC of a random score (mean of 200
   draws, about 0.5).

Run: ``.venv/bin/python bench/validation.py [--quick]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import rankdata, spearmanr

from mobigrasp.grasping import GraspConfig, GraspSet, evaluate_hands, generate_grasps, rg6
from mobigrasp.grasping.generate import working_cloud
from mobigrasp.objects import cuboid, cylinder, milk_carton
from mobigrasp.sim.physics import ContactSettings
from mobigrasp.sim.validation import ValidationConfig, validate_grasps

RESULTS = Path(__file__).resolve().parent / "results"


def emit(record: dict, out: list[dict]) -> None:
    record = {"bench": "validation", **record}
    print(json.dumps(record), flush=True)
    out.append(record)


def auc(score: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney U, ties count half)."""
    pos, neg = int(positive.sum()), int((~positive).sum())
    if pos == 0 or neg == 0:
        return float("nan")
    r = rankdata(score)
    return float((r[positive].sum() - pos * (pos + 1) / 2) / (pos * neg))


def scored_grasps(model, n_good: int, n_bad_per: int, seed: int) -> GraspSet:
    """Generated grasps plus perturbed copies, all with the analytic evaluator's quality."""
    g = rg6()
    cfg = GraspConfig(num_selected=n_good)
    good = generate_grasps(model, g, cfg, seed=seed)
    rng = np.random.default_rng(seed)
    k = len(good) * n_bad_per
    base = np.repeat(good.poses, n_bad_per, axis=0)
    shift = rng.uniform(-1, 1, (k, 3)) * [0.03, 0.015, 0.03]  # grasp x, y, z [m]
    rot = Rotation.from_rotvec(
        rng.normal(size=(k, 3)) / np.sqrt(3) * rng.uniform(0, np.deg2rad(25), (k, 1))
    ).as_matrix()
    bad = np.array(base)
    bad[:, :3, :3] = base[:, :3, :3] @ rot
    bad[:, :3, 3] += np.einsum("nij,nj->ni", base[:, :3, :3], shift)
    poses = np.concatenate([good.poses, bad])
    P, N = working_cloud(model, g, cfg, seed)
    ev = evaluate_hands(
        P,
        N,
        poses[:, :3, 3],
        poses[:, :3, :3],
        np.zeros(1),
        g,
        cfg,
        np.random.default_rng(seed + 1),
    )
    valid = ev.valid[:, 0]
    poses[valid, :3, 3] = ev.centres[valid, 0]  # execute what was scored
    widths = np.concatenate([good.widths, np.repeat(good.widths, n_bad_per)])
    widths = np.where(valid, ev.widths[:, 0], widths)
    return GraspSet(poses, widths, ev.quality[:, 0], None, g.name)


def throughput(model, grasps: GraspSet, trials: int, out: list[dict], repeats: int = 3) -> None:
    full = ValidationConfig(trials=trials)
    variants = {
        "full (elliptic cone, 3 s shake)": full,
        "baseline: no shake": dataclasses.replace(full, shake_duration=0.0),
        "baseline: pyramidal cone": dataclasses.replace(
            full, contact=ContactSettings(cone="pyramidal")
        ),
    }
    rates, outcomes = {}, {}
    walls: dict[str, list[float]] = {name: [] for name in variants}
    results = {}
    for _ in range(repeats):  # round robin, best of `repeats`: the machine is shared
        for name, cfg in variants.items():
            t = time.perf_counter()
            results[name] = validate_grasps(model, grasps, cfg, seed=0)
            walls[name].append(time.perf_counter() - t)
    for name in variants:
        res, wall = results[name], min(walls[name])
        n = len(res.trials)
        sim = sum(r.sim_time for r in res.trials)
        rates[name] = n / wall * 60.0
        outcomes[name] = np.array([r.success for r in res.trials])
        emit(
            {
                "measure": "trials_per_minute",
                "variant": name,
                "object": model.name,
                "trials": n,
                "wall_s": round(wall, 3),
                "repeats": repeats,
                "value": round(rates[name], 1),
                "sim_seconds_per_wall_second": round(sim / wall, 1),
                "mean_success": round(float(np.nanmean(res.sim_success)), 3),  # tested only
            },
            out,
        )
    ref = "full (elliptic cone, 3 s shake)"
    for name in list(variants)[1:]:
        emit(
            {
                "measure": "trials_per_minute_ratio",
                "variant": ref,
                "baseline": name,
                "value": round(rates[ref] / rates[name], 3),
            },
            out,
        )
    emit(
        {
            "measure": "outcome_agreement",
            "variant": "pyramidal vs elliptic cone",
            "value": round(
                float(np.mean(outcomes[ref] == outcomes["baseline: pyramidal cone"])), 3
            ),
        },
        out,
    )


def agreement(models, n_good: int, n_bad: int, trials: int, out: list[dict]) -> None:
    q_all, s_all = [], []
    cfg = ValidationConfig(trials=trials)
    for model in models:
        t = time.perf_counter()
        grasps = scored_grasps(model, n_good, n_bad, seed=0)
        res = validate_grasps(model, grasps, cfg, seed=0)
        tested = np.isfinite(res.sim_success)  # untested grasps (NaN) carry no evidence
        q, s = grasps.quality[tested], res.sim_success[tested]
        q_all.append(q)
        s_all.append(s)
        rho = spearmanr(q, s).statistic if np.ptp(q) > 0 and np.ptp(s) > 0 else float("nan")
        emit(
            {
                "measure": "quality_vs_success",
                "object": model.name,
                "grasps": len(grasps),
                "tested": int(tested.sum()),
                "trials_per_grasp": trials,
                "auc": round(auc(q, s >= 0.5), 3),
                "spearman": round(float(rho), 3),
                "mean_quality": round(float(q.mean()), 3),
                "mean_success": round(float(s.mean()), 3),
                "success_when_quality_0": round(float(s[q == 0].mean()), 3)
                if np.any(q == 0)
                else None,
                "success_when_quality_ge_0.5": round(float(s[q >= 0.5].mean()), 3)
                if np.any(q >= 0.5)
                else None,
                "wall_s": round(time.perf_counter() - t, 1),
            },
            out,
        )
    q, s = np.concatenate(q_all), np.concatenate(s_all)
    rng = np.random.default_rng(0)
    emit(
        {
            "measure": "quality_vs_success",
            "object": "all",
            "grasps": len(q),
            "auc": round(auc(q, s >= 0.5), 3),
            "spearman": round(float(spearmanr(q, s).statistic), 3),
            "baseline_random_score_auc": round(
                float(np.mean([auc(rng.random(len(q)), s >= 0.5) for _ in range(200)])), 3
            ),
        },
        out,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer grasps and trials")
    args = ap.parse_args()
    out: list[dict] = []
    emit(
        {
            "measure": "environment",
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "quick": args.quick,
        },
        out,
    )
    can = cylinder(0.033, 0.12, mass=0.35, name="can")
    box = cuboid(0.06, 0.09, 0.15, mass=0.4, name="box")
    carton = milk_carton(name="carton")
    n_good, n_bad, trials = (6, 2, 2) if args.quick else (12, 3, 3)
    grasps = scored_grasps(can, n_good, 1, seed=0)
    throughput(can, grasps, 2 if args.quick else 3, out)
    agreement([can, box, carton], n_good, n_bad, trials, out)
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(RESULTS / "validation.jsonl", "w") as fh:
        fh.writelines(json.dumps(r) + "\n" for r in out)


if __name__ == "__main__":
    main()
