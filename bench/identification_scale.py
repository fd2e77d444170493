"""Identification against library size: 8, 16 and 32 objects, look-alikes included.

The library: the thesis' four primitives and the four YCB scans (8), then procedural objects of
:mod:`mobigrasp.objects.shapes` in the order seed 0 of the seven families, seed 1, seed 2, then
seed 3 of ``can``, ``curved`` and ``drill`` (24): the library of 16 holds the first 8 of them, so
each library holds the smaller ones, and several seeds of a family are look-alikes of similar
size (``can_s2`` is within 0.3 mm of the YCB soup can). All are stored in a temporary
:class:`~mobigrasp.objects.ObjectLibrary` and loaded back, as the pipeline sees them.

Scenes (seeded): five objects on a 1.6 x 0.8 m table (two of the first 8, one of objects 9-16,
two of 17-32), seeded stable resting poses, DORA beside the table, the fixed ZED2 camera
(HD720, its depth noise) moved per scene as in ``bench/pose_accuracy.py`` (objects at about 1-2
m). Our segmenter cuts the frame; a segment's truth is the object with most of its pixels
(segments mostly of the table or the robot, and those under half one object, are skipped and
counted). Each segment is identified among every library that holds its truth, with both
scorings of :class:`~mobigrasp.perception.IdentifyConfig`: ``rays`` (the previous release's,
the baseline) and ``scene`` (this release's), in the same run on the same segments.

Reported per library size and scoring: known objects identified (top-1 correct) and the share
correct, the ``unknown`` answers, the confusions between near twins (models whose sorted
extents agree within 3 mm, ``TWIN_MM``: the soup can and ``can_s2``, for one), the same
share on the first 8 objects alone (the segments every size sees), the segments of objects
the segmenter cut in two or more (``split``: left out of the share, their answers are in the
JSON), and a confusion summary (which object was taken for which). The registrations
(``estimate_pose``) of one segment are computed once per model and shared by the library
sizes and scorings: a deterministic call, so the answers are those of separate runs, at a
third of the time.

Prints one JSON line per measurement (progress on stderr), then the table; writes
bench/results/identification_scale.json. Usage: ``.venv/bin/python bench/identification_scale.py
[--quick] [--scenes 20] [--seed 0]`` (about 4 minutes on 2 cores). The first run also
decomposes the new meshes for physics (CoACD, cached under ~/.cache/mobigrasp).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
import time
import warnings
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from mobigrasp.objects import YCB_OBJECTS, ObjectLibrary, import_mesh, thesis_object, ycb_mesh
from mobigrasp.objects.shapes import SHAPE_FAMILIES, shape_object
from mobigrasp.perception import IdentifyConfig, TabletopSegmenter, identify, object_cloud
from perception_common import THESIS_NAMES, Recorder, varied_scenes

SIZES = (8, 16, 32)
SCORINGS = {"rays": IdentifyConfig(scoring="rays"), "scene": IdentifyConfig(scoring="scene")}
#: the module, not the function the package exports under its name
identify_mod: Any = importlib.import_module("mobigrasp.perception.identify")
#: objects per scene from the library's three tiers: 1-8, 9-16, 17-32
PER_TIER = (2, 1, 2)
#: near twins: models whose sorted bounding-box extents agree within this [mm] (about a pixel
#: at 1 m, under one sigma of the depth noise at 1.5 m)
TWIN_MM = 3.0


def library_models(model_seed: int = 0) -> list[Any]:
    """The 32 models in library order (see the module docstring), stored and loaded back."""
    models = [thesis_object(n, seed=model_seed) for n in THESIS_NAMES]
    models += [import_mesh(ycb_mesh(n), seed=model_seed) for n in YCB_OBJECTS]
    families = sorted(SHAPE_FAMILIES)
    order = [(f, s) for s in range(4) for f in families][:24]
    models += [shape_object(f, s) for f, s in order]
    with tempfile.TemporaryDirectory() as tmp:
        lib = ObjectLibrary(tmp)
        for m in models:
            lib.add(m)
        return [lib.load(m.name) for m in models]


def scene_objects(models: list[Any], seed: int) -> list[Any]:
    """The scene's objects: PER_TIER of each tier, drawn with ``seed``."""
    rng = np.random.default_rng([seed, 77])
    tiers = [(0, 8), (8, 16), (16, 32)]
    pick: list[int] = []
    for (lo, hi), k in zip(tiers, PER_TIER, strict=True):
        pick += (lo + rng.choice(hi - lo, k, replace=False)).tolist()
    return [models[i] for i in pick]


@contextmanager
def shared_registrations() -> Iterator[dict[str, Any]]:
    """Within the block, identify's ``estimate_pose`` answers each model once per segment
    (clear the returned memo between segments)."""
    memo: dict[str, Any] = {}
    real = identify_mod.estimate_pose

    def once(model: Any, points: Any, **kw: Any) -> Any:
        if model.name not in memo:
            memo[model.name] = real(model, points, **kw)
        return memo[model.name]

    identify_mod.estimate_pose = once
    try:
        yield memo
    finally:
        identify_mod.estimate_pose = real


def extent_gap_mm(a: Any, b: Any) -> float:
    """Largest difference [mm] of two models' sorted bounding-box extents."""
    return float(1000 * np.abs(np.sort(a.extents) - np.sort(b.extents)).max())


def summarise(rec: Recorder, rows: list[dict[str, Any]], models: dict[str, Any]) -> list[str]:
    """Summary and confusion lines per size and scoring; returns the table's lines."""
    first8 = set(list(models)[:8])
    lines = [
        f"{'library':>7} {'scoring':>7} {'segments':>8} {'correct':>8} {'share':>6} "
        f"{'unknown':>7} {'twins':>5} {'first 8':>9} {'share':>6} {'split':>5}"
    ]
    for size in SIZES:
        for scoring in SCORINGS:
            r = [x for x in rows if x["size"] == size and x["scoring"] == scoring]
            parts = [x for x in r if x["split"]]
            r = [x for x in r if not x["split"]]
            if not r:
                continue
            ok = sum(x["label"] == x["truth"] for x in r)
            unknown = sum(x["label"] == "unknown" for x in r)
            r8 = [x for x in r if x["truth"] in first8]
            ok8 = sum(x["label"] == x["truth"] for x in r8)
            conf = Counter((x["truth"], x["label"]) for x in r if x["label"] != x["truth"])
            twins = sum(
                n
                for (t, lab), n in conf.items()
                if lab in models and extent_gap_mm(models[t], models[lab]) < TWIN_MM
            )
            rec(
                kind="summary",
                size=size,
                scoring=scoring,
                segments=len(r),
                correct=ok,
                correct_rate=round(ok / len(r), 4),
                unknown=unknown,
                twin_confusions=twins,
                split_segments=len(parts),
                split_correct=sum(x["label"] == x["truth"] for x in parts),
                first8_segments=len(r8),
                first8_correct=ok8,
                confusions=[
                    {
                        "truth": t,
                        "label": lab,
                        "count": n,
                        "extent_gap_mm": None
                        if lab not in models
                        else round(extent_gap_mm(models[t], models[lab]), 1),
                    }
                    for (t, lab), n in conf.most_common()
                ],
            )
            lines.append(
                f"{size:>7} {scoring:>7} {len(r):>8} {ok:>8} {ok / len(r):>6.1%} {unknown:>7} "
                f"{twins:>5} {ok8:>4}/{len(r8):<4} {ok8 / max(len(r8), 1):>6.1%} {len(parts):>5}"
            )
            top = ", ".join(f"{t} -> {lab} x{n}" for (t, lab), n in conf.most_common(8))
            lines.append(f"{'':>16} confused: {top or 'none'}")
    return lines


def labelled_segments(
    models: list[Any], first: int, count: int, skipped: Counter[str]
) -> Iterator[tuple[int, str, bool, Any, Any, Any]]:
    """(scene seed, truth, split, cloud (N, 3), segment, frame) of our segments of ``count``
    scenes from seed ``first``; ``split``: the truth is the truth of another segment too (the
    segmenter cut the object in parts). Counts in ``skipped`` the segments mostly of no object
    (``support``) and those under half one object (``mixed``)."""
    names = {m.name for m in models}
    seg = TabletopSegmenter()
    for s in range(first, first + count):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scenes = list(varied_scenes(scene_objects(models, s), s, 1))
        for _, sf, frame, _ in scenes:
            kept = []
            for segment in seg.segment(frame):
                overlap = {k: int((sf.mask(k) & segment.mask).sum()) for k in sf.labels}
                truth = max(overlap, key=overlap.__getitem__)
                if truth not in names:  # the table or the robot
                    skipped["support"] += 1
                elif overlap[truth] < 0.5 * segment.mask.sum():
                    skipped["mixed"] += 1
                else:
                    kept.append((truth, segment))
            parts = Counter(t for t, _ in kept)
            for truth, segment in kept:
                pts = object_cloud(frame, segment.mask)
                yield s, truth, parts[truth] > 1, pts, segment, frame


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=20, help="rendered scenes (default 20)")
    ap.add_argument("--quick", action="store_true", help="4 scenes")
    ap.add_argument("--seed", type=int, default=0, help="first scene seed")
    ap.add_argument("--model-seed", type=int, default=0, help="seed of the surface samples")
    args = ap.parse_args()
    n_scenes = 4 if args.quick else args.scenes
    rec = Recorder("identification_scale")
    t0 = time.perf_counter()
    models = library_models(args.model_seed)
    rank = {m.name: i for i, m in enumerate(models)}
    rec(
        kind="config",
        seed=args.seed,
        scenes=n_scenes,
        model_seed=args.model_seed,
        sizes=list(SIZES),
        per_tier=list(PER_TIER),
        library=[m.name for m in models],
        scorings={k: repr(v) for k, v in SCORINGS.items()},
    )
    rows: list[dict[str, Any]] = []
    skipped: Counter[str] = Counter()
    with shared_registrations() as memo:
        for s, truth, split, pts, segment, frame in labelled_segments(
            models, args.seed, n_scenes, skipped
        ):
            memo.clear()
            for size in (n for n in SIZES if rank[truth] < n):
                for scoring, cfg in SCORINGS.items():
                    ident = identify(
                        pts, models[:size], plane=segment.plane, config=cfg, frame=frame
                    )
                    row = {
                        "scene": s,
                        "size": size,
                        "scoring": scoring,
                        "truth": truth,
                        "label": ident.label,
                        "split": split,
                        "points": len(pts),
                        "depth_m": round(float(np.median(pts[:, 2])), 2),
                    }
                    rows.append(row)
                    rec(kind="identification", **row)
            t = time.perf_counter() - t0
            print(f"scene {s}: {len(rows)} answers, {t:.0f} s", file=sys.stderr)
    lines = summarise(rec, rows, {m.name: m for m in models})
    rec(kind="run", skipped_segments=dict(skipped), seconds=round(time.perf_counter() - t0, 1))
    print("\n".join(lines))
    print(f"wrote {rec.save()}")


if __name__ == "__main__":
    main()
