"""Objects the project never saw, added as a user adds theirs, and grasped: ``experiment objects``
on them beside ``experiment ycb`` in the same run.

The set is drawn from :mod:`mobigrasp.objects.shapes` with ``--shape-seed`` (0: the set the
project is developed against; any other seed: a held-out set of the same kinds): a flat box, a
thin tool, a low puck, a can, a curved object, a light foam brick and a drill-sized tool. Each
is written as an STL file and goes through the user's path on the command line:
``objects add-mesh FILE --mass M``, ``objects grasps``, then ``experiment objects`` (stable
resting poses). The baseline is ``experiment ycb`` (our preset, the four YCB objects upright),
run in the same library and the same run.

Writes ``<out>/unseen_objects.json`` (both summaries, the per-object rows with planning times
and failure reasons, the command lines) and the experiments' own reports under ``<out>``.
Usage: ``python bench/unseen_objects.py [--trials 10] [--shape-seed 0] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).parent / "results"


def _cli(*argv: str) -> dict:
    """Run ``mobigrasp ARGV --json``; its JSON output (stderr passes through)."""
    cmd = [sys.executable, "-m", "mobigrasp", *argv, "--json"]
    print("$ mobigrasp " + " ".join(argv), file=sys.stderr, flush=True)
    done = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"`mobigrasp {' '.join(argv)}` failed ({done.returncode}): {done.stdout}")
    return json.loads(done.stdout)


def main() -> None:
    from mobigrasp.objects.shapes import SHAPE_FAMILIES, shape_mesh

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10, help="trials per object")
    ap.add_argument("--seed", type=int, default=0, help="base seed of the placements")
    ap.add_argument("--shape-seed", type=int, default=0, help="seed of the object set")
    ap.add_argument("--families", default=",".join(SHAPE_FAMILIES), help="families to use")
    ap.add_argument("--ycb-trials", type=int, default=None, help="ycb trials (default --trials)")
    ap.add_argument("--out", default="bench_out/unseen_objects", help="output folder")
    ap.add_argument("--workers", type=int, default=None, help="local processes")
    args = ap.parse_args()
    out = Path(args.out)
    lib = out / "library"
    meshes = out / "meshes"
    meshes.mkdir(parents=True, exist_ok=True)
    names = []
    t0 = time.perf_counter()
    for family in args.families.split(","):
        mesh, mass = shape_mesh(family, args.shape_seed)
        name = family if args.shape_seed == 0 else f"{family}_s{args.shape_seed}"
        path = meshes / f"{name}.stl"
        mesh.export(path)
        if not (lib / name).exists():
            _cli(
                "objects",
                "add-mesh",
                str(path),
                "--name",
                name,
                "--mass",
                f"{mass:.4f}",
                "--library",
                str(lib),
            )
        names.append(name)
    _cli("objects", "grasps", *names, "--library", str(lib))
    build_s = time.perf_counter() - t0
    workers = ["--workers", str(args.workers)] if args.workers else []
    ours = _cli(
        "experiment",
        "objects",
        "--objects",
        ",".join(names),
        "--trials",
        str(args.trials),
        "--seed",
        str(args.seed),
        "--library",
        str(lib),
        "--out",
        str(out / "objects"),
        *workers,
    )
    ycb = _cli(
        "experiment",
        "ycb",
        "--trials",
        str(args.ycb_trials or args.trials),
        "--seed",
        str(args.seed),
        "--presets",
        "default",
        "--library",
        str(lib),
        "--out",
        str(out / "ycb"),
        *workers,
    )
    s, y = ours["summary"]["ours"], ycb["summary"]["ours"]
    print(f"{'object':22s} {'success':>8s} {'smooth':>7s} {'plan med':>9s} {'plan max':>9s}")
    for name in names:
        r = s["rows"][name]
        ok = (r["smooth"] + r["non-smooth"]) / r["trials"]
        print(
            f"{name:22s} {100 * ok:7.1f}% {100 * r['smooth'] / r['trials']:6.1f}% "
            f"{r['planning_s_median'] or 0:8.2f}s {r['planning_s_max'] or 0:8.2f}s "
            f"{'; '.join(f'{k} x{v}' for k, v in r['failure_reasons'].items())}"
        )
    print(
        f"{'unseen set':22s} {100 * s['success_rate']:7.1f}% {100 * s['smooth_rate']:6.1f}% "
        f"{s['planning_s_median'] or 0:8.2f}s {s['planning_s_max'] or 0:8.2f}s"
    )
    print(f"{'ycb (baseline)':22s} {100 * y['success_rate']:7.1f}% {100 * y['smooth_rate']:6.1f}%")
    RESULTS.mkdir(exist_ok=True)
    doc = {
        "shape_seed": args.shape_seed,
        "seed": args.seed,
        "trials": args.trials,
        "objects": names,
        "build_s": build_s,
        "unseen": ours["summary"],
        "ycb": ycb["summary"],
        "wall_s": {"objects": ours["wall_s"], "ycb": ycb["wall_s"]},
    }
    (out / "unseen_objects.json").write_text(json.dumps(doc, indent=1, default=float))
    print(f"wrote {out / 'unseen_objects.json'}")


if __name__ == "__main__":
    main()
