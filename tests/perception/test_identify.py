"""Identification among the YCB objects and the thesis' primitives, on the real frames."""

from __future__ import annotations

import numpy as np

from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import RGBDFrame, TabletopSegmenter, identify, object_cloud, size_score


def test_cheezit_is_the_cracker_box(cheezit: RGBDFrame, candidates: list[ObjectModel]) -> None:
    seg = TabletopSegmenter().segment(cheezit)[0]
    pts = object_cloud(cheezit, seg.mask)
    ident = identify(pts, candidates, plane=seg.plane, frame=cheezit)
    assert ident.label == "003_cracker_box", ident.reasons
    assert ident.estimate is not None and ident.estimate.accepted
    assert ident.score == max(ident.scores.values()) > 0
    assert set(ident.scores) == {m.name for m in candidates}


def test_mug_is_unknown(blue_mug: RGBDFrame, candidates: list[ObjectModel]) -> None:
    seg = TabletopSegmenter().segment(blue_mug)[0]
    pts = object_cloud(blue_mug, seg.mask)
    ident = identify(pts, candidates, plane=seg.plane, frame=blue_mug)
    assert ident.label == "unknown" and ident.estimate is None and ident.score == 0.0
    assert all(ident.reasons.values())  # every candidate says why it was turned down


def test_size_cue_ranks_the_right_model_first(
    cheezit: RGBDFrame, candidates: list[ObjectModel]
) -> None:
    seg = TabletopSegmenter().segment(cheezit)[0]
    pts = object_cloud(cheezit, seg.mask)
    scores = {m.name: size_score(m, pts, seg.plane) for m in candidates}
    assert max(scores, key=scores.get) == "003_cracker_box"
    # far too small or far too large objects score (almost) zero
    assert scores["medicine_box"] < 0.05 and scores["005_tomato_soup_can"] < 0.05
    # without a plane the cue still refuses a view larger than the model
    assert size_score(candidates[2], pts, None) < 0.05
    assert 0.0 <= size_score(candidates[0], pts, None) <= 1.0
    assert size_score(candidates[0], np.zeros((3, 3)), None) == 0.0


def test_detect_objects_on_the_real_frame(
    cheezit: RGBDFrame, candidates: list[ObjectModel]
) -> None:
    from mobigrasp.perception import detect_objects

    (det,) = detect_objects(cheezit, candidates)
    assert det.label == "003_cracker_box" and det.segment.label == "003_cracker_box"
    assert det.estimate is not None and det.estimate.accepted and len(det.points) > 1000
    empty = detect_objects(cheezit, [])
    assert (
        empty[0].label == "unknown" and "library is empty" in empty[0].identification.reasons["*"]
    )
