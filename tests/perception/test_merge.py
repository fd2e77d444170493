"""Pieces of one object joined, touching objects kept apart (mobigrasp.perception.merge), on
renders of the simulated cell: a drill lying on its side, which the segmenter cuts in two at its
grip, and a can standing against a foam brick."""

from __future__ import annotations

import functools
import os
import warnings

import numpy as np
import pytest

from mobigrasp.objects.shapes import SHAPE_FAMILIES, shape_object
from mobigrasp.perception import (
    IdentifyConfig,
    RGBDFrame,
    TabletopConfig,
    TabletopSegmenter,
    detect_objects,
    frame_from_sim,
)
from mobigrasp.perception.merge import touching_pairs
from mobigrasp.perception.seg_metrics import best_ious

MODELS = [shape_object(f, 0) for f in SHAPE_FAMILIES]
BY_NAME = {m.name: m for m in MODELS}


@functools.lru_cache(maxsize=2)
def _render(kind: str) -> tuple[RGBDFrame, dict[str, np.ndarray], np.ndarray]:
    """(frame, true masks of the objects, up in the camera frame) of a scene: ``drill`` (scene
    seed 3, the drill in a stable resting pose: on its side) or ``touching`` (the can against
    the long side of the foam brick, both upright)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from mobigrasp.sim import SceneConfig, SimWorld

    if kind == "drill":
        models, placements, scene = (
            [BY_NAME["drill"]],
            None,
            SceneConfig(seed=3, objects=("drill",), resting="stable", settle_time=0.5),
        )
    else:
        can, box = BY_NAME["can"], BY_NAME["foam_brick"]
        models, placements = [can, box], {}
        x = 0.0
        for m, dx in ((box, 0.0), (can, 0.5 * box.extents[0] + 0.5 * can.extents[0] + 0.002)):
            T = np.eye(4)
            T[:3, 3] = [x + dx, 0.0, 0.752 - m.bounds[0, 2]]
            placements[m.name] = T
        scene = SceneConfig(seed=0, objects=tuple(placements), resting="upright", settle_time=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with SimWorld(scene, models, placements=placements) as world:
            sf = world.render()
    frame = frame_from_sim(sf.rgb, sf.depth, sf.intrinsics.K, frame="camera")
    up = sf.T_camera_world.matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
    truth = {m.name: sf.masks[m.name] for m in models}
    return frame, truth, up


def _segmenter(up: np.ndarray) -> TabletopSegmenter:
    return TabletopSegmenter(TabletopConfig(min_area=150), up=up)


@pytest.mark.slow
def test_the_two_pieces_of_a_drill_are_one_detection() -> None:
    frame, truth, up = _render("drill")
    pieces = _segmenter(up).segment(frame)
    assert len(pieces) == 2  # the segmenter cuts it at the grip: what is joined here
    assert best_ious(truth, [s.mask for s in pieces])["drill"] < 0.6
    apart = detect_objects(
        frame, MODELS, segmenter=_segmenter(up), identify_config=IdentifyConfig(merge_pieces=False)
    )
    assert len(apart) == 2 and "drill" not in {d.label for d in apart}
    dets = detect_objects(frame, MODELS, segmenter=_segmenter(up))
    assert [d.label for d in dets] == ["drill"]
    assert best_ious(truth, [dets[0].segment.mask])["drill"] >= 0.8
    assert dets[0].estimate is not None and dets[0].estimate.accepted


@pytest.mark.slow
def test_a_can_against_a_brick_stays_two_objects() -> None:
    frame, truth, up = _render("touching")
    segs = _segmenter(up).segment(frame)
    assert len(segs) == 2
    clouds = [frame.points(s.mask) for s in segs]
    assert touching_pairs([s.mask for s in segs], clouds, 3, 0.01) == [(0, 1)]  # tried
    dets = detect_objects(frame, MODELS, segmenter=_segmenter(up))
    assert sorted(d.label for d in dets) == ["can", "foam_brick"]
    best = best_ious(truth, [d.segment.mask for d in dets])
    assert min(best.values()) >= 0.7, best


def test_touching_pairs_need_both_the_image_and_the_space_gap() -> None:
    a = np.zeros((40, 60), bool)
    b = np.zeros((40, 60), bool)
    a[10:20, 10:20] = True
    b[10:20, 22:30] = True  # 2 px apart in the image
    near = np.array([[0.0, 0.0, 1.0]]), np.array([[0.005, 0.0, 1.0]])
    far = np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, 1.2]])  # 20 cm behind
    assert touching_pairs([a, b], list(near), 3, 0.01) == [(0, 1)]
    assert touching_pairs([a, b], list(near), 1, 0.01) == []  # farther than 1 px
    assert touching_pairs([a, b], list(far), 3, 0.01) == []  # a step in depth between them
    assert touching_pairs([a, b], [near[0], np.zeros((0, 3))], 3, 0.01) == []  # no cloud


@pytest.mark.slow
def test_a_drill_standing_on_its_battery_is_one_segment() -> None:
    """Its grip and body float over the battery behind depth steps, their centroid 16 cm from
    the battery's (over the 15 cm ``attach_distance``): joined through the cells over the plane,
    they are attached (before: the battery alone, IoU 0.49)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from scipy.spatial.transform import Rotation

    from mobigrasp.sim import SceneConfig, SimWorld

    drill = shape_object("drill", 1)
    T = np.eye(4)  # a stable resting pose, as experiment objects drew it (seed 89000)
    R = [[-0.029653, 0.095457, -0.994992], [0.002844, 0.995434, 0.095415], [0.999556, 0, -0.029789]]
    T[:3, :3] = Rotation.from_matrix(R).as_matrix()
    T[:3, 3] = [0.131675, -0.382198, 0.848915]
    scene = SceneConfig(seed=89000, objects=(drill.name,), resting="upright", settle_time=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with SimWorld(scene, [drill], placements={drill.name: T}) as world:
            sf = world.render()
    frame = frame_from_sim(sf.rgb, sf.depth, sf.intrinsics.K, frame="camera")
    up = sf.T_camera_world.matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
    segs = _segmenter(up).segment(frame)
    assert len(segs) == 1
    assert best_ious({"drill": sf.masks[drill.name]}, [segs[0].mask])["drill"] >= 0.8
