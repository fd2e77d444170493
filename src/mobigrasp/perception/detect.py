"""One call from an RGB-D frame to identified, posed objects (segment -> cloud -> identity)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import PerceptionError
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception.cloud import CloudFilterConfig, object_cloud
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.identify import Identification, IdentifyConfig, identify
from mobigrasp.perception.merge import merge_pieces
from mobigrasp.perception.pose import PoseConfig, PoseEstimate
from mobigrasp.perception.segmentation import Segment, Segmenter, TabletopSegmenter

__all__ = ["Detection", "detect_objects"]


@dataclass(frozen=True)
class Detection:
    """One object in a frame: its segment (labelled), cloud (N, 3) [m] camera frame, and
    identity with the accepted pose (``estimate`` None when unknown)."""

    segment: Segment
    points: NDArray[np.float64]
    identification: Identification

    @property
    def label(self) -> str:
        return self.identification.label

    @property
    def score(self) -> float:
        return self.identification.score

    @property
    def estimate(self) -> PoseEstimate | None:
        return self.identification.estimate


def detect_objects(
    frame: RGBDFrame,
    models: Sequence[ObjectModel],
    *,
    segmenter: Segmenter | None = None,
    cloud_config: CloudFilterConfig | None = None,
    pose_config: PoseConfig | None = None,
    identify_config: IdentifyConfig | None = None,
) -> list[Detection]:
    """Segment ``frame``, clean each segment's cloud, identify it among ``models`` and pose it.

    Returns one detection per segment (largest first; the pieces of one object joined, see
    :mod:`mobigrasp.perception.merge`); an empty list when nothing stands on the support
    plane. Raises PerceptionError for a frame without depth or without a plane.
    """
    segs = (segmenter or TabletopSegmenter()).segment(frame)
    clouds: list[NDArray[np.float64]] = []
    idents: list[Identification] = []
    for seg in segs:
        try:
            pts = object_cloud(frame, seg.mask, cloud_config)
        except PerceptionError as e:
            clouds.append(np.zeros((0, 3)))
            idents.append(Identification("unknown", 0.0, None, {}, {"*": str(e)}))
            continue
        if models:
            ident = identify(
                pts,
                models,
                plane=seg.plane,
                pose_config=pose_config,
                config=identify_config,
                frame=frame,
            )
        else:
            ident = Identification("unknown", 0.0, None, {}, {"*": "the object library is empty"})
        clouds.append(pts)
        idents.append(ident)
    segs, clouds, idents = merge_pieces(
        frame,
        segs,
        clouds,
        idents,
        models,
        cloud_config=cloud_config,
        pose_config=pose_config,
        identify_config=identify_config,
    )
    return [
        Detection(seg.with_label(ident.label, ident.score), pts, ident)
        for seg, pts, ident in zip(segs, clouds, idents, strict=True)
    ]
