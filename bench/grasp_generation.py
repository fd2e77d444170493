"""Grasp generation speed and yield: GPD-style search vs random hand poses, RG6, per object.

Measurements, all in one run on the same object models and the same checks:

- ``gpd_style``: :func:`mobigrasp.grasping.generate_grasps` at default settings (seeded local
  frames, hand rotations and depths, NMS, ``num_selected`` = 200);
- ``random_poses`` (the baseline): the same number of hand evaluations, at hand poses drawn
  uniformly (centre in the object's bounding box grown by 2 cm, rotation uniform on SO(3)), put
  through the same finger placement, collision, antipodal and quality checks
  (:func:`mobigrasp.grasping.evaluate_hands`) and the same NMS; ``random_poses_same_time``:
  the same baseline with as many hands as fit in the CPU time the GPD-style search took;
- ``all_objects``: all objects in one :func:`generate_grasps_many` call, serial and with the
  local process pool (2 workers), with the total wall time.

Per object and method: wall time, kept grasps, grasps per second, the kept grasps' mean
quality, and the fraction of evaluated hands that pass every check. Objects: the thesis'
primitives from ``mobigrasp.objects`` (bottle, box, carton, medicine box; trimesh stand-ins when
the objects package is missing) and the four YCB scans in ``../shared/data/ycb``.

Prints one JSON line per measurement and writes them to bench/results/grasp_generation.json.
Usage: ``.venv/bin/python bench/grasp_generation.py [--quick]``.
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
from scipy.spatial.transform import Rotation

from mobigrasp.grasping import (
    GraspConfig,
    GraspSet,
    evaluate_hands,
    generate_grasps,
    generate_grasps_many,
    non_maximum_suppression,
    rg6,
    working_cloud,
)
from mobigrasp.objects.model import ObjectModel, PhysicalProperties

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("MOBIGRASP_SHARED", REPO.parent / "shared")) / "data"
YCB = ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "006_mustard_bottle")
PRIMITIVES = ("bottle", "box", "carton", "medicine_box")
STAND_INS = {  # used only when mobigrasp.objects has no thesis_object
    "bottle": ("cylinder", (0.0375, 0.22)),
    "box": ("box", (0.06, 0.06, 0.16)),
    "carton": ("box", (0.072, 0.097, 0.215)),
    "medicine_box": ("box", (0.10, 0.045, 0.03)),
}


def _trimesh_model(name: str) -> ObjectModel:
    import trimesh

    kind, dims = STAND_INS[name]
    if kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=dims[0], height=dims[1], sections=96)
    else:
        mesh = trimesh.creation.box(extents=dims)
    mesh.apply_translation([0.0, 0.0, mesh.extents[2] / 2.0])
    pts, face = trimesh.sample.sample_surface(mesh, int(mesh.area / 0.003**2), seed=0)
    return ObjectModel(
        name,
        mesh.vertices,
        mesh.faces,
        pts,
        mesh.face_normals[face],
        PhysicalProperties(0.2),
        kind=kind,
    )


def load_objects(quick: bool) -> list[ObjectModel]:
    prims = PRIMITIVES[:2] if quick else PRIMITIVES
    scans = YCB[:1] if quick else YCB
    try:
        from mobigrasp.objects import import_mesh, thesis_object

        models = [thesis_object(n) for n in prims]
        models += [import_mesh(SHARED / "ycb" / "meshes" / f"{n}_textured.gltf") for n in scans]
        return models
    except ImportError:
        import trimesh

        models = [_trimesh_model(n) for n in prims]
        for n in scans:
            mesh = trimesh.load(SHARED / "ycb" / "meshes" / f"{n}_textured.gltf", force="mesh")
            pts, face = trimesh.sample.sample_surface(mesh, int(mesh.area / 0.003**2), seed=0)
            models.append(
                ObjectModel(
                    n,
                    mesh.vertices,
                    mesh.faces,
                    pts,
                    mesh.face_normals[face],
                    PhysicalProperties(0.2),
                )
            )
        return models


def random_pose_grasps(
    model: ObjectModel, budget: int, cfg: GraspConfig, seed: int
) -> tuple[GraspSet, int, int, int]:
    """Baseline: ``budget`` uniformly random hand poses through the same checks and NMS.

    Returns the kept grasps, the number of hands evaluated, the number that passed and the
    number of distinct grasps among those (NMS without the ``num_selected`` cap).
    """
    gripper = rg6()
    rng = np.random.default_rng(seed)
    P, N = working_cloud(model, gripper, cfg, seed)
    lo, hi = P.min(axis=0) - 0.02, P.max(axis=0) + 0.02
    centres = rng.uniform(lo, hi, (budget, 3))
    R = Rotation.random(budget, random_state=seed).as_matrix()
    ev = evaluate_hands(P, N, centres, R, np.zeros(1), gripper, cfg, rng)
    ci = np.flatnonzero(ev.valid[:, 0])
    if len(ci) == 0:
        return GraspSet.empty(gripper.name), budget, 0, 0
    q = ev.quality[ci, 0]
    poses = np.tile(np.eye(4), (len(ci), 1, 1))
    poses[:, :3, :3] = R[ci]
    poses[:, :3, 3] = ev.centres[ci, 0]
    order = np.argsort(-q, kind="stable")
    distinct = non_maximum_suppression(
        poses[order], q[order], translation=cfg.nms_translation, rotation=cfg.nms_rotation
    )
    keep = distinct[: cfg.num_selected]
    idx = ci[order][keep]
    g = GraspSet(poses[order][keep], ev.widths[idx, 0], q[order][keep], None, gripper.name)
    return g, budget, len(ci), len(distinct)


def _record(
    obj: str,
    method: str,
    seconds: float,
    cpu: float,
    g: GraspSet,
    tried: int,
    passed: int,
    distinct: int,
    **extra: Any,
) -> dict[str, Any]:
    return {
        "bench": "grasp_generation",
        "object": obj,
        "method": method,
        "gripper": "rg6",
        "seconds": round(seconds, 3),
        "cpu_seconds": round(cpu, 3),
        "grasps": len(g),
        "distinct_grasps": distinct,
        "grasps_per_s": round(len(g) / seconds, 1) if seconds > 0 else None,
        "mean_quality": round(float(np.mean(g.quality)), 3) if len(g) else None,
        "hands_evaluated": tried,
        "hands_passed": passed,
        "pass_fraction": round(passed / tried, 4) if tried else None,
        **extra,
    }


def _gpd_counts(model: ObjectModel, cfg: GraspConfig, seed: int) -> tuple[int, int, int]:
    """Hands evaluated, passed and distinct (uncapped NMS) in the GPD-style search: a re-run of
    its search, untimed."""
    from mobigrasp.grasping import hand_rotations, local_frames

    gripper = rg6()
    rng = np.random.default_rng(seed)
    P, N = working_cloud(model, gripper, cfg, seed)
    seeds = np.sort(rng.choice(len(P), size=min(cfg.num_samples, len(P)), replace=False))
    normal, axis = local_frames(P, N, seeds, cfg.frame_radius)
    R = hand_rotations(normal, axis, cfg.num_closing, cfg.num_orientations)
    per = R.shape[1]
    depths = cfg.depth_step * (1.0 + np.arange(cfg.num_depths))
    ev = evaluate_hands(
        P, N, np.repeat(P[seeds], per, axis=0), R.reshape(-1, 3, 3), depths, gripper, cfg, rng
    )
    ci, di = np.nonzero(ev.valid)
    q = ev.quality[ci, di]
    order = np.lexsort((-di, -q))
    poses = np.tile(np.eye(4), (len(ci), 1, 1))
    poses[:, :3, :3] = R.reshape(-1, 3, 3)[ci[order]]
    poses[:, :3, 3] = ev.centres[ci[order], di[order]]
    distinct = non_maximum_suppression(
        poses, q[order], translation=cfg.nms_translation, rotation=cfg.nms_rotation
    )
    return ev.counts["tried"], ev.counts["valid"], len(distinct)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 objects instead of 8")
    args = ap.parse_args()
    cfg = GraspConfig()
    models = load_objects(args.quick)
    records: list[dict[str, Any]] = []

    def emit(r: dict[str, Any]) -> None:
        r["machine"] = f"{platform.machine()} {os.cpu_count()} cpu"
        print(json.dumps(r), flush=True)
        records.append(r)

    for i, m in enumerate(models):
        t0, c0 = time.perf_counter(), time.process_time()
        g = generate_grasps(m, rg6(), cfg, seed=i)
        t_gpd, c_gpd = time.perf_counter() - t0, time.process_time() - c0
        tried, passed, distinct = _gpd_counts(m, cfg, i)
        emit(_record(m.name, "gpd_style", t_gpd, c_gpd, g, tried, passed, distinct))
        t0, c0 = time.perf_counter(), time.process_time()
        gb, btried, bpassed, bdistinct = random_pose_grasps(m, tried, cfg, seed=i)
        t_base, c_base = time.perf_counter() - t0, time.process_time() - c0
        emit(
            _record(
                m.name,
                "random_poses",
                t_base,
                c_base,
                gb,
                btried,
                bpassed,
                bdistinct,
                pass_ratio_gpd_over_random=round((passed / tried) / max(bpassed / btried, 1e-9), 2),
                distinct_ratio_gpd_over_random=round(distinct / max(bdistinct, 1), 2),
                cpu_ratio_random_over_gpd=round(c_base / c_gpd, 2),
            )
        )
        # the same CPU time instead of the same number of hands
        budget = max(1, int(tried * c_gpd / c_base))
        t0, c0 = time.perf_counter(), time.process_time()
        gt, ttried, tpassed, tdistinct = random_pose_grasps(m, budget, cfg, seed=i)
        t_t, c_t = time.perf_counter() - t0, time.process_time() - c0
        emit(
            _record(
                m.name,
                "random_poses_same_time",
                t_t,
                c_t,
                gt,
                ttried,
                tpassed,
                tdistinct,
                distinct_ratio_gpd_over_random=round(distinct / max(tdistinct, 1), 2),
                grasps_ratio_gpd_over_random=round(len(g) / max(len(gt), 1), 2),
            )
        )

    seeds = list(range(len(models)))
    for backend, workers in (("serial", 1), ("local", 2)):
        t0 = time.perf_counter()
        sets = generate_grasps_many(
            models,
            rg6(),
            cfg,
            seeds,
            backend=backend,  # type: ignore[arg-type]
            workers=workers,
        )
        wall = time.perf_counter() - t0
        emit(
            {
                "bench": "grasp_generation",
                "object": "all_objects",
                "method": f"{backend}_x{workers}",
                "objects": len(models),
                "seconds": round(wall, 2),
                "min_grasps": min(len(s) for s in sets),
                "objects_with_100": sum(len(s) >= 100 for s in sets),
            }
        )
    out = REPO / "bench" / "results" / "grasp_generation.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(records, indent=1) + "\n")
    tmp.replace(out)


if __name__ == "__main__":
    main()
