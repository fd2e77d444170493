"""Segmentation of low objects (2 and 3 cm tall) 1-2 m from the camera, and false segments.

Rendered views (HD720, the ZED2 noise model, DORA beside the table in its ready pose, shadows
on) of one procedural object lying on the table (``shape_object``: ``thin_tool`` at most 2 cm
tall, ``flat_box`` 2.5-3.5 cm; ``--families`` adds ``puck``), the camera at a Euclidean
distance of ``--distances`` from the object, 30-50 deg above the table and at a seeded azimuth
on the table's +x side, so that the robot, its arm crossing the table's height and its shadow
are often in view. Each view is rendered twice in the same world: the object in a colour of
the simulation's palette (by seed), and in a colour close to the table's (``TABLE_LIKE``), which
the colour test mostly takes for the table's. Empty-table views (no object, the same camera
draws) count false segments alone.

Settings, measured on the same frames in the same run:

- ``before``: the segmenter as it was (``low_objects = false``, ``min_region_fraction = 0``);
- ``new``: this release's defaults;
- ``new_low_by_depth``: with ``low_by_depth`` (low components of the table's colour kept when
  they rise clear of the noise);
- ``new_area400``: the defaults with ``TabletopConfig``'s own ``min_area`` (400 px) instead of
  the pipeline's (150 px at HD720, ``SegmentationConfig.min_area_hd720``), which every other
  setting uses.

Per setting, family, distance and colour: views, recall (a mask of IoU >= 0.5), the share of
views with IoU >= 0.7, the median IoU, and false segments (segments with under 30 % of their
pixels on the object); per setting and distance on the empty table: views with a false
segment and their count. Segmentation time: per setting, the median over the frames of each
frame's fastest of ``--repeats`` runs (interleaved).

Prints one JSON line per measurement and a Markdown table, and writes
bench/results/thin_segmentation.json.
Usage: ``.venv/bin/python bench/thin_segmentation.py [--quick] [--seeds 8] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from collections import defaultdict
from typing import Any

import numpy as np

from mobigrasp.objects.shapes import SHAPE_FAMILIES, shape_object
from mobigrasp.perception import TabletopConfig, TabletopSegmenter, frame_from_sim
from mobigrasp.perception.seg_metrics import best_ious
from perception_common import Recorder

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before MuJoCo, imported with the sim

MODE = "1280x720"
AREA = 150  # the pipeline's smallest segment at HD720 (SegmentationConfig.min_area_hd720)
SETTINGS = {
    "before": TabletopConfig(min_area=AREA, low_objects=False, min_region_fraction=0.0),
    "new": TabletopConfig(min_area=AREA),
    "new_low_by_depth": TabletopConfig(min_area=AREA, low_by_depth=True),
    "new_area400": TabletopConfig(),
}
#: the simulation's object palette (sim/objects.py), one colour per seed
PALETTE = (
    (0.85, 0.30, 0.25),
    (0.25, 0.55, 0.85),
    (0.95, 0.75, 0.20),
    (0.35, 0.70, 0.35),
    (0.65, 0.40, 0.75),
    (0.95, 0.55, 0.20),
    (0.30, 0.75, 0.75),
    (0.80, 0.45, 0.55),
)
TABLE_LIKE = (0.67, 0.56, 0.42)  # the table top is (0.72, 0.60, 0.45): a few Lab units off
TABLE_TOP = 0.75  # [m] the default table's top


def view_pose(
    family: str | None, seed: int, distance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(camera position, camera target, T_world_object (4, 4)) of one view [m], world frame:
    the object at a seeded place and yaw on the table, the camera ``distance`` from it."""
    k = 0 if family is None else 1 + sorted(SHAPE_FAMILIES).index(family)
    rng = np.random.default_rng([seed, round(distance * 100), k])
    p = np.array([rng.uniform(-0.35, 0.35), rng.uniform(-0.2, 0.25), TABLE_TOP])
    el, az = np.radians(rng.uniform(30.0, 50.0)), rng.uniform(-0.5, 0.9)
    target = p + np.r_[rng.uniform(-0.1, 0.1, 2), 0.0]
    position = p + distance * np.array(
        [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
    )
    yaw = rng.uniform(-np.pi, np.pi)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T[:3, 3] = p + np.array([0.0, 0.0, 0.001])
    return position, target, T


def render_views(family: str | None, seed: int, distance: float) -> list[tuple[str, Any]]:
    """[(colour, SimFrame)]: the palette and table-like colours of the object, or the empty
    table's one frame (``family`` None)."""
    import mujoco

    from mobigrasp.sim import SceneConfig, SimWorld
    from mobigrasp.sim.camera import CameraConfig

    position, target, T = view_pose(family, seed, distance)
    models = [] if family is None else [shape_object(family, seed)]
    names = tuple(m.name for m in models)
    camera = CameraConfig(mode=MODE, position=tuple(position), target=tuple(target))
    scene = SceneConfig(
        seed=seed, objects=names, resting="upright", shadows=True, camera=camera, settle_time=0.3
    )
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with SimWorld(scene, models, placements={n: T for n in names}) as world:
            if not names:
                return [("none", world.render())]
            geom = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, f"{names[0]}/visual")
            for colour, rgb in (("palette", PALETTE[seed % 8]), ("table", TABLE_LIKE)):
                world.model.geom_rgba[geom, :3] = rgb
                out.append((colour, world.render()))
    return out


def measure(sf: Any, repeats: int) -> tuple[dict[str, list[np.ndarray]], dict[str, float]]:
    """({setting: masks}, {setting: fastest time [s]}) of one frame, settings interleaved."""
    frame_args = (sf.rgb, sf.depth, sf.intrinsics.K)
    up = sf.T_camera_world.matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
    masks: dict[str, list[np.ndarray]] = {}
    best = dict.fromkeys(SETTINGS, np.inf)
    for _ in range(repeats):
        for name, cfg in SETTINGS.items():
            frame = frame_from_sim(*frame_args, frame="camera")  # nothing cached
            seg = TabletopSegmenter(cfg, up=up)
            t0 = time.perf_counter()
            segments = seg.segment(frame)
            best[name] = min(best[name], time.perf_counter() - t0)
            masks[name] = [s.mask for s in segments]
    return masks, best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8, help="views per family and distance")
    ap.add_argument("--seed", type=int, default=0, help="first seed")
    ap.add_argument("--distances", default="1.0,1.5,2.0", help="[m] camera to object")
    ap.add_argument("--families", default="thin_tool,flat_box")
    ap.add_argument("--repeats", type=int, default=2, help="timed runs per frame and setting")
    ap.add_argument("--quick", action="store_true", help="3 seeds, distances 1.5 and 2.0")
    args = ap.parse_args()
    seeds = range(args.seed, args.seed + (3 if args.quick else args.seeds))
    distances = [1.5, 2.0] if args.quick else [float(d) for d in args.distances.split(",")]
    families = args.families.split(",")
    rec = Recorder("thin_segmentation")
    ious: dict[tuple[str, str, float, str], list[float]] = defaultdict(list)
    false: dict[tuple[str, str, float, str], int] = defaultdict(int)
    empty: dict[tuple[str, float], list[int]] = defaultdict(list)  # false segments per view
    times: dict[str, list[float]] = defaultdict(list)
    heights: dict[str, list[float]] = defaultdict(list)
    t_start = time.time()
    for family in [*families, None]:
        for d in distances:
            for seed in seeds:
                for colour, sf in render_views(family, seed, d):
                    masks, best = measure(sf, args.repeats)
                    truth = {n: m for n, m in sf.masks.items() if n not in ("table", "robot")}
                    on_object = np.zeros(sf.rgb.shape[:2], bool)
                    for m in truth.values():
                        on_object |= m
                    key_f = family or "empty"
                    row: dict[str, Any] = {"family": key_f, "distance": d, "seed": seed}
                    for name, ms in masks.items():
                        times[name].append(best[name])
                        n_false = sum(1 for m in ms if (m & on_object).sum() < 0.3 * m.sum())
                        false[(name, key_f, d, colour)] += n_false
                        got = best_ious(truth, ms, min_pixels=50)  # {} when out of view
                        if family is None:
                            empty[(name, d)].append(n_false)
                        elif got:
                            ious[(name, key_f, d, colour)].append(next(iter(got.values())))
                        row[name] = (round(next(iter(got.values())), 3) if got else None, n_false)
                    if family is not None and colour == "palette":
                        model = shape_object(family, seed)
                        heights[family].append(float(np.ptp(np.asarray(model.vertices)[:, 2])))
                    print(f"{colour:8s} {row}  [{time.time() - t_start:.0f} s]", flush=True)
    table = [
        "| setting | object | distance [m] | colour | views | recall | IoU >= 0.7 | median IoU "
        "| false segments |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in SETTINGS:
        for family in families:
            for d in distances:
                for colour in ("palette", "table"):
                    v = np.asarray(ious[(name, family, d, colour)])
                    recall, good = float(np.mean(v >= 0.5)), float(np.mean(v >= 0.7))
                    med, n_false = float(np.median(v)), false[(name, family, d, colour)]
                    rec(
                        setting=name,
                        family=family,
                        distance=d,
                        colour=colour,
                        views=len(v),
                        recall=round(recall, 3),
                        iou70=round(good, 3),
                        median_iou=round(med, 3),
                        false_segments=n_false,
                    )
                    table.append(
                        f"| {name} | {family} | {d:.1f} | {colour} | {len(v)} | {recall:.2f} "
                        f"| {good:.2f} | {med:.2f} | {n_false} |"
                    )
        for d in distances:
            e = np.asarray(empty[(name, d)])
            rec(
                setting=name,
                family="empty",
                distance=d,
                views=len(e),
                views_with_false=int((e > 0).sum()),
                false_segments=int(e.sum()),
            )
            table.append(
                f"| {name} | empty table | {d:.1f} | - | {len(e)} | - | - | - "
                f"| {int(e.sum())} in {int((e > 0).sum())} views |"
            )
    table += ["", "| setting | segment [ms], median | p95 | frames |", "| --- | --- | --- | --- |"]
    for name, t in times.items():
        ms = 1000 * np.asarray(t)
        med, p95 = float(np.median(ms)), float(np.percentile(ms, 95))
        rec(
            setting=name,
            segment_ms_median=round(med, 2),
            segment_ms_p95=round(p95, 2),
            frames=len(ms),
        )
        table.append(f"| {name} | {med:.1f} | {p95:.1f} | {len(ms)} |")
    for family, hs in heights.items():
        rec(family=family, height_min_m=round(min(hs), 4), height_max_m=round(max(hs), 4))
    print("\n".join(table))
    print(f"wrote {rec.save()} in {time.time() - t_start:.0f} s")


if __name__ == "__main__":
    main()
