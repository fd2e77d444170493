"""Planning speed: analytic IK vs a numerical baseline, and grasp choice for ~200 grasps.

Measurements, all in one run on the same poses and grasps:

- ``ik``: the closed-form UR10 IK (``ArmKinematics.ik_closest``, nearest the seed) against the
  baseline, a numerical IK (scipy ``least_squares`` on the pose error from the same seed), on
  random reachable poses; reports the median time per pose, the success rate (pose error under
  1e-6) and the ratio of baseline time to analytic time. ``ik_batch`` adds the analytic IK of
  all poses in one vectorised call (all 8 branches per pose).
- ``grasp_choice``: ``choose_grasp`` with the default ``cost`` rule and with the thesis'
  ``closest`` rule (the baseline) on the same ~200 grasps around a box on a table, the
  other objects' clouds included.
- ``plan_motion``: a whole-body plan with the base out of reach (base placement included).

Prints one JSON line per measurement and writes them to bench/results/planning.jsonl.
Usage: ``python bench/planning.py [--poses 300] [--grasps 200] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.planning import (
    Box,
    GraspChoiceConfig,
    Scene,
    choose_grasp,
    dora_planning_model,
    plan_motion,
)

Q_READY = np.array([np.pi, -2.2, 2.0, -1.4, -1.57, 0.0])
TABLE_TOP = 0.75


def _numerical_ik(kin, T_target: np.ndarray, seed: np.ndarray) -> np.ndarray:
    R_t = T_target[:3, :3]

    def residual(q: np.ndarray) -> np.ndarray:
        T = kin.fk(q)
        rot = Rotation.from_matrix(R_t.T @ T[:3, :3]).as_rotvec()
        return np.concatenate([T[:3, 3] - T_target[:3, 3], rot])

    res = least_squares(residual, seed, bounds=(kin.q_min, kin.q_max), xtol=1e-12, ftol=1e-12)
    return res.x


def bench_ik(n: int, rng: np.random.Generator) -> list[dict]:
    kin = dora_planning_model().kin
    q_true = rng.uniform(-np.pi, np.pi, (n, 6))
    q_true[:, 2] = rng.uniform(-np.pi, np.pi, n)
    T = kin.fk(q_true)
    seeds = np.clip(q_true + rng.normal(0.0, 0.3, (n, 6)), kin.q_min, kin.q_max)
    rows = []
    for label, solve in (
        ("analytic", lambda T_, s: kin.ik_closest(T_, s)),
        ("scipy_least_squares", lambda T_, s: _numerical_ik(kin, T_, s)),
    ):
        times, ok = [], 0
        for Ti, si in zip(T, seeds):
            t0 = time.perf_counter()
            q = solve(Ti, si)
            times.append(time.perf_counter() - t0)
            ok += bool(np.abs(kin.fk(q) - Ti).max() < 1e-6)
        rows.append(
            {
                "bench": "planning",
                "case": "ik",
                "method": label,
                "poses": n,
                "median_ms": 1e3 * float(np.median(times)),
                "p90_ms": 1e3 * float(np.percentile(times, 90)),
                "success_rate": ok / n,
            }
        )
    rows[1]["ratio_to_analytic"] = rows[1]["median_ms"] / rows[0]["median_ms"]
    t0 = time.perf_counter()
    _, valid = kin.ik_branches(T)
    dt = time.perf_counter() - t0
    rows.append(
        {
            "bench": "planning",
            "case": "ik_batch",
            "method": "analytic_all_branches",
            "poses": n,
            "per_pose_us": 1e6 * dt / n,
            "mean_branches": float(valid.sum(axis=1).mean()),
        }
    )
    return rows


def _grasps_around_box(centre: np.ndarray, n: int, rng: np.random.Generator) -> GraspSet:
    """Grasps on a 6 x 6 x 15 cm box: random approach directions (some pointing up), the
    closing direction across the box, centres on the box's axis."""
    poses = []
    for _ in range(n):
        az = rng.uniform(-np.pi, np.pi)
        el = rng.uniform(-np.pi / 2, np.pi / 3)  # from straight down to 60 degrees upwards
        x = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        y = np.cross(x, rng.normal(size=3))
        y /= np.linalg.norm(y)
        T = np.eye(4)
        T[:3, :3] = np.stack([x, y, np.cross(x, y)], axis=1)
        T[:3, 3] = centre + np.array([0.0, 0.0, rng.uniform(-0.04, 0.05)])
        poses.append(T)
    sim = rng.uniform(0.2, 1.0, n)
    sim[rng.random(n) < 0.3] = np.nan
    return GraspSet(
        np.array(poses), rng.uniform(0.055, 0.08, n), rng.uniform(0.1, 1.0, n), sim, "rg6", "base"
    )


def bench_choice(n: int, repeats: int, rng: np.random.Generator) -> list[dict]:
    model = dora_planning_model()
    table = Box.table((1.05, 0.0), (0.8, 1.2), TABLE_TOP, frame="base")
    centre = np.array([0.8, 0.0, TABLE_TOP + 0.075])
    others = np.concatenate(
        [
            c + rng.uniform(-0.03, 0.03, (400, 3)) * [1, 1, 2.5]
            for c in (centre + np.array([0.0, 0.15, 0.0]), centre + np.array([0.12, -0.12, 0.0]))
        ]
    )
    scene = Scene(table=table, obstacles=others)
    grasps = _grasps_around_box(centre, n, rng)
    rows = []
    for rule in ("closest", "cost"):
        cfg = GraspChoiceConfig(rule=rule)  # type: ignore[arg-type]
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            choice = choose_grasp(grasps, model, Q_READY, scene, config=cfg)
            times.append(time.perf_counter() - t0)
        stages: dict[str, int] = {}
        for r in choice.records:
            stages[r.stage] = stages.get(r.stage, 0) + 1
        rows.append(
            {
                "bench": "planning",
                "case": "grasp_choice",
                "rule": rule,
                "grasps": n,
                "obstacle_points": len(others),
                "median_ms": 1e3 * float(np.median(times)),
                "chosen": choice.index,
                "arm_cost": choice.terms["arm"],
                "stages": stages,
            }
        )
    rows[1]["ratio_to_closest"] = rows[1]["median_ms"] / rows[0]["median_ms"]
    # whole-body: base out of reach, table in the world
    world_table = Box.table((1.0, 0.0), (0.8, 1.2), TABLE_TOP, frame="world")
    moved = np.array(grasps.poses)
    moved[:, :3, 3] += [-0.05, 0.3, 0.0]  # the box at (0.75, 0.3) on the world table
    gw = GraspSet(
        moved,
        grasps.widths,
        grasps.quality,
        grasps.sim_success,
        "rg6",
        "world",
    )
    times = []
    plan = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = plan_motion(gw, model, (-2.0, 0.3, 0.0), Q_READY, world_table)
        times.append(time.perf_counter() - t0)
    assert plan is not None
    rows.append(
        {
            "bench": "planning",
            "case": "plan_motion",
            "grasps": n,
            "median_ms": 1e3 * float(np.median(times)),
            **{k: v for k, v in plan.summary().items() if k != "rule"},
        }
    )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=300)
    ap.add_argument("--grasps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = bench_ik(args.poses, rng) + bench_choice(args.grasps, args.repeats, rng)
    out = Path(__file__).resolve().parent / "results" / "planning.jsonl"
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w") as f:
        for row in rows:
            row["machine"] = platform.machine()
            line = json.dumps(row)
            print(line)
            f.write(line + "\n")


if __name__ == "__main__":
    main()
