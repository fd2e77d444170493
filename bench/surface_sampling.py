"""Surface cloud sampling: our vectorised Poisson-disk sampler vs Open3D's, on the same meshes.

Measurements, all in one run on the same meshes (the thesis' four primitives and the four YCB
scans in ../shared/data/ycb, repaired as the library imports them):

- ``ours``: :func:`mobigrasp.objects.sample_surface` (Poisson disk, 3 mm spacing, seed 0);
- ``open3d`` (the baseline): ``TriangleMesh.sample_points_poisson_disk`` asked for the same
  number of points (its weighted sample elimination, ``init_factor`` 5);
- ``uniform``: plain area-weighted sampling of the same number of points, for reference.

Per mesh and method: the median wall time over ``--repeats`` runs, the point count, the smallest
and the median nearest-neighbour distance (blue noise: smallest close to median), and the
coverage gap: the largest distance from 5000 uniform probe points to the nearest sample. The
``ours`` rows also give ``speedup_vs_open3d`` (open3d time / our time).

Prints one JSON line per measurement and writes them to bench/results/surface_sampling.jsonl.
Usage: ``.venv/bin/python bench/surface_sampling.py [--repeats 3] [--spacing 0.003]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from mobigrasp.objects import load_mesh, repair_mesh, sample_surface
from mobigrasp.objects.primitives import THESIS_OBJECTS, carton_mesh, cuboid_mesh, cylinder_mesh

ROOT = Path(__file__).resolve().parents[1]
YCB = ROOT.parent / "shared" / "data" / "ycb" / "meshes"


def meshes() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, (gen, params, _) in THESIS_OBJECTS.items():
        make = {"cuboid": cuboid_mesh, "cylinder": cylinder_mesh, "carton": carton_mesh}[gen]
        out[name] = make(**params)
    for path in sorted(YCB.glob("*.gltf")):
        out[path.stem.replace("_textured", "")] = repair_mesh(load_mesh(path)[0])[0]
    return out


def quality(pts: np.ndarray, probe: np.ndarray) -> dict[str, float]:
    d, _ = cKDTree(pts).query(pts, k=2)
    gap, _ = cKDTree(pts).query(probe)
    return {
        "nn_min_mm": round(float(d[:, 1].min()) * 1e3, 3),
        "nn_median_mm": round(float(np.median(d[:, 1])) * 1e3, 3),
        "coverage_gap_mm": round(float(gap.max()) * 1e3, 3),
    }


def timed(fn: Any, repeats: int) -> tuple[float, Any]:
    times, result = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--spacing", type=float, default=0.003)
    args = ap.parse_args()
    import open3d as o3d

    rows = []
    for name, mesh in meshes().items():
        probe, _ = sample_surface(mesh, method="uniform", count=5000, seed=123)
        t_ours, (pts, _) = timed(
            lambda m=mesh: sample_surface(m, spacing=args.spacing), args.repeats
        )
        n = len(pts)
        o3m = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(np.asarray(mesh.vertices)),
            o3d.utility.Vector3iVector(np.asarray(mesh.faces, dtype=np.int32)),
        )
        o3d.utility.random.seed(0)
        t_o3d, pc = timed(lambda o3m=o3m, n=n: o3m.sample_points_poisson_disk(n), args.repeats)
        t_uni, (upts, _) = timed(
            lambda m=mesh, n=n: sample_surface(m, method="uniform", count=n, seed=0), args.repeats
        )
        for method, t, p in (
            ("ours", t_ours, pts),
            ("open3d", t_o3d, np.asarray(pc.points)),
            ("uniform", t_uni, upts),
        ):
            row = {
                "bench": "surface_sampling",
                "mesh": name,
                "method": method,
                "spacing_mm": args.spacing * 1e3,
                "points": len(p),
                "time_s": round(t, 4),
                **quality(p, probe),
            }
            if method == "ours":
                row["speedup_vs_open3d"] = round(t_o3d / t, 2)
            rows.append(row)
            print(json.dumps(row), flush=True)
    out = ROOT / "bench" / "results" / "surface_sampling.jsonl"
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "bench": "surface_sampling",
        "machine": platform.processor() or platform.machine(),
        "repeats": args.repeats,
    }
    out.write_text("\n".join(json.dumps(r) for r in [meta, *rows]) + "\n")


if __name__ == "__main__":
    main()
