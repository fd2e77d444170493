"""Pose accuracy: the ``default`` preset beside the thesis' recipe on rendered DORA scenes.

For every object of every scene (ZED2-like camera, HD720, stereo depth noise
sigma_z = z^2 * 0.2 / (f * 0.12)), the object's cloud is taken from the ground-truth instance
mask (so segmentation errors do not enter), and both presets estimate ``T_camera_object`` from
the same cloud (``default`` with the support plane our segmenter fits and the frame for its
free-space check). Reported per preset: symmetry-aware ADD-S (median, p95), success rate (ADD-S
< 5 mm and < 10 % of the object's diameter), acceptance rate, time per estimate (median), and
the ratio of the thesis' time to ours. Also: identification of our own segments among the
scene's objects (share correct, truth = the instance with the largest overlap). Times are warm:
the per-model caches (resting poses, distance field, k-d tree) are built once before timing, as
in an online loop.

Prints one JSON line per measurement and writes bench/results/pose_accuracy.json.
Usage: ``.venv/bin/python bench/pose_accuracy.py [--quick] [--seeds N]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from mobigrasp.perception import (
    TabletopSegmenter,
    detect_objects,
    estimate_pose,
    object_cloud,
    pose_preset,
)
from perception_common import Recorder, add_s, sim_scenes, stats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 scenes instead of 8")
    ap.add_argument("--seeds", type=int, default=None)
    args = ap.parse_args()
    n = args.seeds or (2 if args.quick else 8)
    rec = Recorder("pose_accuracy")
    presets = {"default": pose_preset("default"), "thesis": pose_preset("thesis")}
    res: dict[str, dict[str, list[float]]] = {
        k: {"adds": [], "time": [], "success": [], "accepted": []} for k in presets
    }
    seg = TabletopSegmenter()
    ident_ok: list[float] = []
    for sf, frame, models in sim_scenes(list(range(n))):
        plane = seg.support_plane(frame)
        # identification: our segments, the scene's objects as candidates, truth by overlap
        for det in detect_objects(frame, list(models.values())):
            truth = max(sf.labels, key=lambda k: (sf.mask(k) & det.segment.mask).sum())
            ident_ok.append(float(det.label == truth))
            rec(kind="identification", truth=truth, label=det.label, score=round(det.score, 3))
        for name, model in models.items():
            mask = sf.mask(name)
            if (mask & frame.valid).sum() < 50:
                continue
            pts = object_cloud(frame, mask)
            T_true = sf.T_camera_objects[name].matrix
            z = float(np.median(pts[:, 2]))
            for key, cfg in presets.items():
                kw = {"plane": plane, "frame": frame} if key == "default" else {}
                if key == "default":  # build the model's caches (resting poses, distance
                    estimate_pose(model, pts, config=cfg, **kw)  # field) once, as online
                est = estimate_pose(model, pts, config=cfg, **kw)
                if est.T_camera_object is None:
                    e = float("inf")
                else:
                    e = add_s(np.asarray(model.points), est.T_camera_object.matrix, T_true)
                ok = e < 0.005 and e < 0.1 * model.diameter
                r = res[key]
                r["adds"].append(e)
                r["time"].append(est.seconds)
                r["success"].append(float(ok))
                r["accepted"].append(float(est.accepted))
                rec(
                    kind="estimate",
                    preset=key,
                    object=name,
                    depth_m=round(z, 3),
                    add_s_mm=round(1000 * e, 2),
                    success=ok,
                    accepted=est.accepted,
                    seconds=round(est.seconds, 4),
                    reason=est.reason,
                )
    for key, r in res.items():
        a = stats([1000 * x for x in r["adds"]])
        rec(
            kind="summary",
            preset=key,
            estimates=a["n"],
            add_s_median_mm=a.get("median"),
            add_s_p95_mm=a.get("p95"),
            success_rate=float(np.mean(r["success"])),
            accepted_rate=float(np.mean(r["accepted"])),
            seconds_median=float(np.median(r["time"])),
        )
    rec(
        kind="identification_summary",
        segments=len(ident_ok),
        correct_rate=float(np.mean(ident_ok)) if ident_ok else None,
    )
    rec(
        kind="ratio",
        thesis_over_default_time=float(
            np.median(res["thesis"]["time"]) / np.median(res["default"]["time"])
        ),
    )
    print(f"wrote {rec.save()}")


if __name__ == "__main__":
    main()
