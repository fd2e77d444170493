"""Pieces of one object joined: two touching segments that one library model, in one pose,
explains together.

The segmenter breaks components at depth steps, so that objects standing side by side come
apart. One object can have such a step inside it: a drill lying on its side steps from its
battery's top down to its grip and up to its body, and comes as two segments; a bowl may break
at its rim. Each piece alone fits no model well, or the wrong one (a can, a banana).

:func:`merge_pieces` tries each pair of touching segments (their masks within
``merge_gap_px`` of each other in the image and their clouds within ``merge_gap`` in space) as
one: the union's cloud is identified among all the models, and the pair is joined when a model
is accepted for it and its pose puts both pieces on the model's surface as a pose of each
piece alone would have to (the pose's ``min_fitness`` of its points within
``inlier_distance``). Two objects that only touch (a can beside a box) fail it, as no one model
explains both. The test runs again on what was joined, until no pair joins.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import PerceptionError
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception.cloud import CloudFilterConfig, object_cloud
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.identify import UNKNOWN, Identification, IdentifyConfig, identify
from mobigrasp.perception.pose import PoseConfig
from mobigrasp.perception.pose_scoring import score_pose
from mobigrasp.perception.segmentation import Segment

__all__ = ["merge_pieces", "touching_pairs"]

_GAP_POINTS = 1500  # cloud points per piece for the spatial gap (a subsample)


def touching_pairs(
    masks: Sequence[NDArray[np.bool_]],
    clouds: Sequence[NDArray[np.float64]],
    gap_px: int,
    gap: float,
) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, i < j, of segments whose masks (H, W) come within ``gap_px`` pixels of
    each other and whose clouds (N, 3) [m] within ``gap`` [m] (the nearest points of
    subsamples)."""
    import cv2
    from scipy.spatial import cKDTree

    k = 2 * gap_px + 1
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    boxes = [_box(m, gap_px) for m in masks]
    rng = np.random.default_rng(0)
    picked = [
        c if len(c) <= _GAP_POINTS else c[rng.choice(len(c), _GAP_POINTS, replace=False)]
        for c in clouds
    ]
    pairs = []
    for i, j in combinations(range(len(masks)), 2):
        (a0, a1, b0, b1), (c0, c1, d0, d1) = boxes[i], boxes[j]
        v0, v1, u0, u1 = max(a0, c0), min(a1, c1), max(b0, d0), min(b1, d1)
        if v0 >= v1 or u0 >= u1 or len(picked[i]) == 0 or len(picked[j]) == 0:
            continue
        # the pixels near piece i (its mask grown by gap_px) where piece j is: in the boxes'
        # overlap, with the grown mask cut from a window gap_px wider on each side
        w0, w1, x0, x1 = v0 - gap_px, v1 + gap_px, u0 - gap_px, u1 + gap_px
        H, W = masks[i].shape
        win = (slice(max(w0, 0), min(w1, H)), slice(max(x0, 0), min(x1, W)))
        grown = cv2.dilate(masks[i][win].astype(np.uint8), kernel) > 0
        inner = (
            slice(v0 - win[0].start, v1 - win[0].start),
            slice(u0 - win[1].start, u1 - win[1].start),
        )
        if not (grown[inner] & masks[j][v0:v1, u0:u1]).any():
            continue
        d, _ = cKDTree(picked[j]).query(picked[i], distance_upper_bound=gap)
        if np.isfinite(d).any():
            pairs.append((i, j))
    return pairs


def _box(mask: NDArray[np.bool_], pad: int) -> tuple[int, int, int, int]:
    """(v0, v1, u0, u1) the mask's pixel box grown by ``pad``, inside the image."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return (0, 0, 0, 0)
    H, W = mask.shape
    return (
        max(int(rows[0]) - pad, 0),
        min(int(rows[-1]) + 1 + pad, H),
        max(int(cols[0]) - pad, 0),
        min(int(cols[-1]) + 1 + pad, W),
    )


def _explains(
    model: ObjectModel,
    ident: Identification,
    pieces: Sequence[NDArray[np.float64]],
    cfg: PoseConfig,
) -> bool:
    """Whether the accepted pose of ``ident`` puts each piece's points on ``model`` as a pose of
    the piece alone would have to be: ``min_fitness`` of them within ``inlier_distance``."""
    est = ident.estimate
    if est is None or est.T_camera_object is None:
        return False
    T = est.T_camera_object.matrix
    for pts in pieces:
        fitness = score_pose(model, pts, T, cfg.inlier_distance)[0] if len(pts) else 0.0
        if fitness < cfg.min_fitness:
            return False
    return True


def merge_pieces(
    frame: RGBDFrame,
    segments: Sequence[Segment],
    clouds: Sequence[NDArray[np.float64]],
    identities: Sequence[Identification],
    models: Sequence[ObjectModel],
    *,
    cloud_config: CloudFilterConfig | None = None,
    pose_config: PoseConfig | None = None,
    identify_config: IdentifyConfig | None = None,
) -> tuple[list[Segment], list[NDArray[np.float64]], list[Identification]]:
    """The segments (with their clouds (N, 3) [m], camera frame, and identities) after joining
    the pieces of one object (module doc). A joined segment takes the place of its first piece,
    its mask the union, its cloud made again from that mask, its identity the union's. Nothing
    is joined without models or with ``merge_pieces`` off."""
    cfg = identify_config or IdentifyConfig()
    segs, pts, ids = list(segments), list(clouds), list(identities)
    if not cfg.merge_pieces or not models or len(segs) < 2:
        return segs, pts, ids
    by_name = {m.name: m for m in models}
    tried: set[tuple[bytes, bytes]] = set()
    for _ in range(len(segs) - 1):  # each join removes a segment
        joined = False
        for i, j in touching_pairs([s.mask for s in segs], pts, cfg.merge_gap_px, cfg.merge_gap):
            key = (np.packbits(segs[i].mask).tobytes(), np.packbits(segs[j].mask).tobytes())
            if key in tried:
                continue
            tried.add(key)
            mask = segs[i].mask | segs[j].mask
            try:
                union = object_cloud(frame, mask, cloud_config)
            except PerceptionError:
                continue
            ident = identify(
                union,
                models,
                plane=segs[i].plane,
                pose_config=pose_config,
                config=cfg,
                frame=frame,
            )
            if ident.label == UNKNOWN or not _explains(
                by_name[ident.label], ident, (pts[i], pts[j]), pose_config or PoseConfig()
            ):
                continue
            seg = Segment(mask, max(segs[i].score, segs[j].score), plane=segs[i].plane)
            segs[i], pts[i], ids[i] = seg, union, ident
            del segs[j], pts[j], ids[j]
            joined = True
            break
        if not joined:
            break
    return segs, pts, ids
