"""Per-stage latency of the online perception on HD720 frames, and end to end.

On rendered DORA scenes (HD720, ZED2-like noise), each stage is timed separately (median of
``--repeats`` warm runs per frame): ``segment`` (support plane + components + full-resolution
masks), ``clouds`` (mask -> points + statistical outlier removal, all segments), ``pose`` (the
known object of each segment, ``default`` preset), ``identify`` (all scene objects as
candidates, with poses), ``localize`` (tag detection + bundle PnP + depth refinement).
End to end: ``segment + clouds + pose + localize`` for all segments (known identities), for
the first segment only (the online case: one target), and with identification; the
baseline is the same pipeline with the thesis' pose recipe, measured in the
same run on the same frames (target: 33 ms median, one camera frame at 30 Hz).

Prints one JSON line per measurement and writes bench/results/perception_latency.json.
Usage: ``.venv/bin/python bench/perception_latency.py [--quick] [--repeats 3]``.
"""

# ruff: noqa: B023  (the timed closures run at once, inside the iteration that makes them)
from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mobigrasp.localization import TagLayout, localize
from mobigrasp.perception import (
    TabletopSegmenter,
    estimate_pose,
    identify,
    object_cloud,
    pose_preset,
)
from mobigrasp.robot.specs import DoraSpec
from perception_common import Recorder, sim_scenes, stats

CPU: dict[str, list[float]] = {}


def timed(fn: Callable[[], Any], repeats: int, key: str = "") -> tuple[float, Any]:
    """Median wall time [s] of ``repeats`` warm runs (and their CPU time, kept under ``key``:
    the machine is shared, so wall time includes waiting for a core)."""
    out = fn()  # warm-up (caches, lazy imports)
    ts, cs = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        ts.append(time.perf_counter() - t)
        cs.append(time.process_time() - c)
    if key:
        CPU.setdefault(key, []).append(1000 * float(np.median(cs)))
    return float(np.median(ts)), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 frames instead of 6")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rec = Recorder("perception_latency")
    seg = TabletopSegmenter()
    layout = TagLayout.from_specs(DoraSpec().tags)
    presets = {"default": pose_preset("default"), "thesis": pose_preset("thesis")}
    acc: dict[str, list[float]] = {}

    def add(key: str, v: float) -> None:
        acc.setdefault(key, []).append(1000 * v)

    for sf, frame, models in sim_scenes(list(range(2 if args.quick else 6))):
        t_seg, segs = timed(lambda: seg.segment(frame), args.repeats, "segment")
        t_cloud, clouds = timed(
            lambda: [object_cloud(frame, s.mask) for s in segs], args.repeats, "clouds"
        )
        # the ground-truth object of each segment (largest overlap with the instance masks)
        names = [max(models, key=lambda n: (sf.mask(n) & s.mask).sum()) for s in segs]
        t_loc, _ = timed(lambda: localize(frame, layout), args.repeats, "localize")
        row: dict[str, Any] = {
            "seed_frame": sf.time,
            "segments": len(segs),
            "segment_ms": 1000 * t_seg,
            "clouds_ms": 1000 * t_cloud,
            "localize_ms": 1000 * t_loc,
        }
        add("segment", t_seg)
        add("clouds", t_cloud)
        add("localize", t_loc)
        for key, cfg in presets.items():

            def poses(cfg=cfg, key=key) -> list[Any]:
                return [
                    estimate_pose(
                        models[n],
                        p,
                        plane=s.plane,
                        config=cfg,
                        frame=frame if key == "default" else None,
                    )
                    for n, s, p in zip(names, segs, clouds)
                ]

            reps = 1 if key == "thesis" else args.repeats
            t_pose, _ = timed(poses, reps, f"pose_{key}")
            row[f"pose_{key}_ms"] = 1000 * t_pose
            add(f"pose_{key}", t_pose)
            add(f"end_to_end_{key}", t_seg + t_cloud + t_pose + t_loc)
        # the online case: one target (the first segment), its cloud, pose, and the robot
        t_c1, c1 = timed(lambda: object_cloud(frame, segs[0].mask), args.repeats, "cloud_target")
        t_p1, _ = timed(
            lambda: estimate_pose(models[names[0]], c1, plane=segs[0].plane, frame=frame),
            args.repeats,
            "pose_target",
        )
        add("end_to_end_target_default", t_seg + t_c1 + t_p1 + t_loc)
        cands = list(models.values())
        t_id, _ = timed(
            lambda: [identify(p, cands, plane=s.plane, frame=frame) for s, p in zip(segs, clouds)],
            1,
        )
        row["identify_default_ms"] = 1000 * t_id
        add("identify_default", t_id)
        add("end_to_end_identify_default", t_seg + t_cloud + t_id + t_loc)
        rec(
            kind="frame",
            mode=sf.mode,
            **{k: round(v, 2) if isinstance(v, float) else v for k, v in row.items()},
        )
    for key, v in acc.items():
        rec(kind="stage", stage=key, unit="ms", clock="wall", **stats(v))
    for key, v in CPU.items():
        rec(kind="stage", stage=key, unit="ms", clock="cpu", **stats(v))
    cpu_e2e = [
        sum(CPU[k][i] for k in ("segment", "clouds", "pose_default", "localize"))
        for i in range(len(CPU["segment"]))
    ]
    rec(kind="stage", stage="end_to_end_default", unit="ms", clock="cpu", **stats(cpu_e2e))
    cpu_t = [
        sum(CPU[k][i] for k in ("segment", "cloud_target", "pose_target", "localize"))
        for i in range(len(CPU["segment"]))
    ]
    rec(kind="stage", stage="end_to_end_target_default", unit="ms", clock="cpu", **stats(cpu_t))
    rec(
        kind="ratio",
        end_to_end_thesis_over_default=float(
            np.median(acc["end_to_end_thesis"]) / np.median(acc["end_to_end_default"])
        ),
        target_ms=33.0,
        end_to_end_default_median_ms=float(np.median(acc["end_to_end_default"])),
    )
    print(f"wrote {rec.save()}")


if __name__ == "__main__":
    main()
