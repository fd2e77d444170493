"""Render time of the fixed ZED2 camera per mode: RGB, +depth (with noise), +segmentation,
and true stereo (left + right renders, StereoSGBM depth).

The baseline is the RGB-only render at the same mode, measured in the same run; each line
reports the median time of ``--repeats`` renders and its ratio to that baseline. Scene: the
default DORA scene (table, three objects, robot). Writes bench/results/sim_render.jsonl.
Usage: ``python bench/sim_render.py [--repeats 5] [--modes 672x376,1280x720]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> None:
    from mobigrasp.sim import CAMERA_MODES, CameraConfig, SceneConfig, SimWorld

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--modes", default=",".join(CAMERA_MODES))
    args = ap.parse_args()
    out = Path(__file__).resolve().parent / "results" / "sim_render.jsonl"
    out.parent.mkdir(parents=True, exist_ok=True)
    kinds = {
        "rgb": dict(depth=False, segmentation=False),
        "rgb+depth": dict(depth=True, segmentation=False),
        "rgb+depth+segmentation": dict(depth=True, segmentation=True),
    }
    stereo_cfg = SceneConfig(camera=CameraConfig(depth_source="stereo"))
    with SimWorld() as world, SimWorld(stereo_cfg) as stereo, out.open("a") as fh:
        for mode in args.modes.split(","):
            world.render(mode, depth=True, segmentation=True)  # warm-up: GL context, buffers
            stereo.render(mode, depth=True, segmentation=False)
            medians = {}
            for kind, kw in (*kinds.items(), ("rgb+stereo-sgbm-depth", None)):
                times = []
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    if kw is None:  # true stereo: right-eye render + StereoSGBM
                        stereo.render(mode, depth=True, segmentation=False)
                    else:
                        world.render(mode, **kw)
                    times.append(time.perf_counter() - t0)
                medians[kind] = float(np.median(times))
                r = {
                    "bench": "sim_render",
                    "mode": mode,
                    "kind": kind,
                    "median_seconds": round(medians[kind], 4),
                    "fps": round(1.0 / medians[kind], 2),
                    "vs_rgb_only": round(medians[kind] / medians["rgb"], 3),
                    "repeats": args.repeats,
                    "machine": platform.node(),
                    "gl": os.environ.get("MUJOCO_GL"),
                }
                line = json.dumps(r)
                print(line)
                fh.write(line + "\n")


if __name__ == "__main__":
    main()
