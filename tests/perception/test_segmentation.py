"""Tabletop segmentation on synthetic renders and on the real frames."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from perception_synth import render_depth, table_scene_pose
from scipy.spatial import cKDTree

from mobigrasp.config import from_mapping
from mobigrasp.errors import ConfigError, PerceptionError
from mobigrasp.objects.primitives import cuboid, cylinder
from mobigrasp.perception import (
    CameraIntrinsics,
    RGBDFrame,
    Segment,
    TabletopConfig,
    TabletopSegmenter,
    choose_target,
    draw_overlay,
    fit_support_plane,
    object_cloud,
)

INTR = CameraIntrinsics(460.0, 460.0, 319.5, 239.5, 640, 480)


@functools.lru_cache(maxsize=8)
def _synthetic(noise: float = 0.0, missing: float = 0.0, seed: int = 0):
    box = cuboid(0.08, 0.12, 0.18, name="box")
    can = cylinder(0.035, 0.1, name="can")
    p0, n, T_box = table_scene_pose(box, x=-0.12, y=0.0, yaw=0.4)
    _, _, T_can = table_scene_pose(can, x=0.15, y=0.05, yaw=0.0)
    depth = render_depth(INTR, p0, n, [(box, T_box), (can, T_can)], noise=noise, seed=seed)
    rng = np.random.default_rng(seed)
    depth[rng.random(depth.shape) < missing] = np.nan
    frame = RGBDFrame(np.full((480, 640, 3), 120, np.uint8), depth, INTR)
    return frame, (box, T_box), (can, T_can), (p0, n)


def _truth_mask(model, T) -> np.ndarray:
    """Pixels where ``model`` is the visible surface of the clean render."""
    _, (box, T_box), (can, T_can), (p0, n) = _synthetic()
    clean = render_depth(INTR, p0, n, [(box, T_box), (can, T_can)])
    d = render_depth(INTR, None, None, [(model, T)])
    return np.isfinite(d) & (np.abs(d - clean) < 0.003)


def test_support_plane_recovered() -> None:
    frame, _, _, (p0, n) = _synthetic()
    plane = fit_support_plane(frame.organized_cloud(2))
    assert np.degrees(np.arccos(abs(plane.n @ n))) < 0.5
    assert abs(plane.height(p0[None])[0]) < 2e-3
    assert plane.height(np.zeros((1, 3)))[0] > 0  # the camera is above the table


@pytest.mark.parametrize("missing", [0.0, 0.38])
def test_two_objects_segmented(missing: float) -> None:
    frame, (box, T_box), (can, T_can), _ = _synthetic(noise=0.002, missing=missing)
    segs = TabletopSegmenter().segment(frame)
    assert len(segs) == 2
    for model, T in ((box, T_box), (can, T_can)):
        truth = _truth_mask(model, T)
        iou = [(s.mask & truth).sum() / (s.mask | truth).sum() for s in segs]
        assert max(iou) > 0.85
    assert all(0 < s.score <= 1 and s.plane is not None for s in segs)
    u0, v0, u1, v1 = segs[0].bbox
    assert segs[0].mask[v0:v1, u0:u1].sum() == segs[0].area


def _coverage(ours: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    a = float((cKDTree(ours).query(ref)[0] < 0.005).mean())
    b = float((cKDTree(ref).query(ours)[0] < 0.005).mean())
    return a, b


@pytest.mark.parametrize("name", ["cheezit", "blue_mug"])
def test_real_frame_main_object_segmented(name: str, shared_data: Path, request) -> None:
    frame = request.getfixturevalue(name)
    ref = np.load(shared_data / "real_rgbd" / name / "object_points.npy")
    segs = TabletopSegmenter().segment(frame)
    assert segs, "nothing segmented"
    best = max(_coverage(object_cloud(frame, s.mask), ref) for s in segs)
    assert best[0] >= 0.8 and best[1] >= 0.8, best


def test_no_support_plane_is_an_error() -> None:
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.3, 4.0, (480, 640)).astype(np.float32)  # a cloud with no plane
    frame = RGBDFrame(np.zeros((480, 640, 3), np.uint8), depth, INTR)
    with pytest.raises(PerceptionError, match="no support plane"):
        TabletopSegmenter().segment(frame)


def test_empty_table_gives_no_segment() -> None:
    p0 = np.array([0.0, 0.0, 0.9])
    n = np.array([0.0, -0.64, -0.77])
    depth = render_depth(INTR, p0, n / np.linalg.norm(n), [], noise=0.002)
    assert (
        TabletopSegmenter().segment(RGBDFrame(np.zeros((480, 640, 3), np.uint8), depth, INTR)) == []
    )


@pytest.mark.parametrize("fill", [np.nan, 0.0])
def test_frame_without_depth_is_an_error(fill: float) -> None:
    frame = RGBDFrame(np.zeros((480, 640, 3), np.uint8), np.full((480, 640), fill), INTR)
    with pytest.raises(PerceptionError, match="have depth"):
        TabletopSegmenter().segment(frame)


def test_config_is_checked() -> None:
    with pytest.raises(ConfigError, match="plane_threshold"):
        from_mapping(TabletopConfig, {"plane_threshold": -1.0})
    with pytest.raises(ConfigError, match="unknown key"):
        from_mapping(TabletopConfig, {"plane_treshold": 0.01})


def test_choose_target_by_name_index_and_prompt(tmp_path: Path) -> None:
    frame, *_ = _synthetic()
    segs = TabletopSegmenter().segment(frame)
    segs = [segs[0].with_label("box", 0.9), segs[1].with_label("unknown", 0.0)]
    assert choose_target(segs, name="box") == 0
    assert choose_target(segs, index=1) == 1
    with pytest.raises(PerceptionError, match="no detection was identified as 'mug'"):
        choose_target(segs, name="mug")
    with pytest.raises(PerceptionError, match="out of range"):
        choose_target(segs, index=5)
    with pytest.raises(PerceptionError, match="2 detections and no target"):
        choose_target(segs)
    said: list[str] = []
    k = choose_target(
        segs,
        interactive=True,
        frame=frame,
        overlay_path=tmp_path / "o.png",
        ask=lambda prompt: "1",
        out=said.append,
    )
    assert k == 1 and (tmp_path / "o.png").exists() and any("[1] unknown" in s for s in said)
    with pytest.raises(PerceptionError, match="no object was detected"):
        choose_target([])


def test_overlay_draws_masks() -> None:
    frame, *_ = _synthetic()
    seg = Segment(np.zeros((480, 640), bool), 1.0)
    img = draw_overlay(frame, [*TabletopSegmenter().segment(frame), seg])
    assert img.shape == (480, 640, 3) and not np.array_equal(img, frame.rgb)


def test_limit_refines_only_the_largest_segments() -> None:
    frame, *_ = _synthetic(noise=0.002)
    seg = TabletopSegmenter()
    every = seg.segment(frame)
    one = seg.segment(frame, limit=1)
    assert len(one) == 1 and len(seg.segment(frame, limit=5)) == len(every)
    assert np.array_equal(one[0].mask, every[0].mask)  # the same mask as without the limit
    with pytest.raises(PerceptionError, match="limit"):
        seg.segment(frame, limit=0)
