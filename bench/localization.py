"""Robot pose from DORA's AprilTags against the simulation's ground truth, with 3, 2 and 1 tags.

On rendered DORA scenes (HD720, ZED2-like depth noise; the robot base moved per scene), the tags
are detected once; the robot pose is then solved from every subset of the detected tags
(3 / 2 / 1 visible: the others as if occluded) by the ``default`` bundle PnP, with and without
the depth term, and by the thesis' per-tag depth recipe (the baseline). Reported per method and
tag count: translation error [mm], rotation error [deg] (median, p95), reprojection error [px]
and solve time [ms]; detection time separately.

Prints one JSON line per measurement and writes bench/results/localization.json.
Usage: ``.venv/bin/python bench/localization.py [--quick]``.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from mobigrasp.errors import LocalizationError
from mobigrasp.geometry import RigidTransform
from mobigrasp.localization import LocalizationConfig, TagLayout, detect_tags, estimate_base_pose
from mobigrasp.robot.specs import DoraSpec
from perception_common import Recorder, sim_scenes, stats

METHODS = {
    "default": LocalizationConfig(),  # bundle PnP on the corners
    "default_depth": LocalizationConfig(use_depth=True),
    "thesis": LocalizationConfig(method="thesis"),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 scenes instead of 6")
    args = ap.parse_args()
    rec = Recorder("localization")
    layout = TagLayout.from_specs(DoraSpec().tags)
    res: dict[tuple[str, int], dict[str, list[float]]] = {}
    det_ms: list[float] = []
    for sf, frame, _ in sim_scenes(list(range(2 if args.quick else 6)), move_robot=True):
        t = time.perf_counter()
        dets = detect_tags(frame.rgb)
        det_ms.append(1000 * (time.perf_counter() - t))
        T_true = sf.T_camera_base.renamed(parent="camera")
        seen = [d for d in dets if d.tag_id in layout.poses]
        for k in range(1, len(seen) + 1):
            for subset in itertools.combinations(seen, k):
                for name, cfg in METHODS.items():
                    t = time.perf_counter()
                    try:
                        pose = estimate_base_pose(
                            subset, layout, frame.intrinsics, depth=frame.depth, config=cfg
                        )
                    except LocalizationError as e:
                        rec(kind="solve", method=name, tags=k, failed=str(e))
                        continue
                    ms = 1000 * (time.perf_counter() - t)
                    dt, dr = pose.T_camera_base.distance_to(
                        RigidTransform(T_true.matrix, "camera", "base")
                    )
                    r = res.setdefault((name, k), {"t": [], "r": [], "px": [], "ms": []})
                    r["t"].append(1000 * dt)
                    r["r"].append(float(np.degrees(dr)))
                    r["px"].append(pose.reprojection_px)
                    r["ms"].append(ms)
                    rec(
                        kind="solve",
                        method=name,
                        tags=k,
                        ids=[d.tag_id for d in subset],
                        t_err_mm=round(1000 * dt, 2),
                        r_err_deg=round(float(np.degrees(dr)), 3),
                        reproj_px=round(pose.reprojection_px, 3),
                        ms=round(ms, 2),
                    )
    rec(kind="detect", unit="ms", **stats(det_ms))
    for (name, k), r in sorted(res.items(), key=lambda x: (x[0][1], x[0][0]), reverse=True):
        rec(
            kind="summary",
            method=name,
            tags=k,
            t_err_mm=stats(r["t"]),
            r_err_deg=stats(r["r"]),
            reproj_px_median=float(np.median(r["px"])),
            ms_median=float(np.median(r["ms"])),
        )
    for k in (3, 2, 1):
        if ("thesis", k) in res and ("default_depth", k) in res:
            rec(
                kind="ratio",
                tags=k,
                thesis_over_default_t_err=float(
                    np.median(res[("thesis", k)]["t"]) / np.median(res[("default_depth", k)]["t"])
                ),
            )
    print(f"wrote {rec.save()}")


if __name__ == "__main__":
    main()
