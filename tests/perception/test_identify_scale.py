"""Identification in a library with look-alikes, on a rendered ZED2 scene (MuJoCo + noise).

The library: the four YCB objects, the thesis' four primitives and four procedural look-alikes
(two cans, 7.4 and 7.2 cm across beside the YCB soup can's 6.8; two flat boxes beside the
medicine box and the sugar box). The scene: five of them on the table in seeded stable poses,
seen by the fixed camera at 1.2-1.6 m. The segmenter finds four of them (the medicine box,
3 cm tall and lying flat, is missed at this distance: issue 13's segmentation work). On these
four segments the previous release's scoring (``rays``) names one wrongly; see
bench/identification_scale.py for the figures at 8, 16 and 32 objects.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np
import pytest

from mobigrasp.config import from_mapping
from mobigrasp.errors import ConfigError
from mobigrasp.objects.model import ObjectModel
from mobigrasp.perception import (
    IdentifyConfig,
    Plane,
    PoseConfig,
    TabletopSegmenter,
    estimate_pose,
    identify,
    object_cloud,
    ray_cost,
)
from mobigrasp.perception.identify import _hidden_share, _levelled, _scene_costs, _settle_grid
from mobigrasp.perception.pose_scoring import _model_data, noise_sigma

LOOK_ALIKES = (("can", 0), ("can", 1), ("flat_box", 0), ("flat_box", 1))
SCENE = ("005_tomato_soup_can", "can", "medicine_box", "flat_box_s1", "box")


@pytest.fixture(scope="module")
def library(candidates: list[ObjectModel]) -> list[ObjectModel]:
    from mobigrasp.objects.shapes import shape_object

    return list(candidates) + [shape_object(f, s) for f, s in LOOK_ALIKES]


@pytest.fixture(scope="module")
def segments(library: list[ObjectModel]) -> list[tuple[str, np.ndarray, Any, Any]]:
    """(truth, cloud (N, 3) [m], segment, frame) of each segment of the rendered scene; the
    truth is the object with most of the segment's pixels."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from mobigrasp.perception import frame_from_sim
    from mobigrasp.sim import SceneConfig, SimWorld

    by_name = {m.name: m for m in library}
    cfg = SceneConfig(seed=0, objects=SCENE, robot=False, settle_time=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with SimWorld(cfg, objects=[by_name[n] for n in SCENE]) as world:
            sf = world.render()
    frame = frame_from_sim(sf.rgb, sf.depth, sf.intrinsics.K, frame="camera")
    out = []
    for seg in TabletopSegmenter().segment(frame):
        overlap = {k: int((sf.mask(k) & seg.mask).sum()) for k in sf.labels}
        truth = max(overlap, key=overlap.__getitem__)
        out.append((truth, object_cloud(frame, seg.mask), seg, frame))
    return out


def _segment_of(segments: list[tuple[str, np.ndarray, Any, Any]], name: str) -> tuple[Any, ...]:
    return next(s for s in segments if s[0] == name)


def test_every_object_is_told_from_its_look_alikes(
    segments: list[tuple[str, np.ndarray, Any, Any]], library: list[ObjectModel]
) -> None:
    found = [s[0] for s in segments]
    assert len(found) == len(set(found)) and set(found) >= set(SCENE) - {"medicine_box"}
    for truth, pts, seg, frame in segments:
        ident = identify(pts, library, plane=seg.plane, frame=frame)
        assert ident.label == truth, (truth, ident.label, ident.reasons[truth])
        assert ident.estimate is not None and ident.estimate.accepted


def test_a_too_wide_look_alike_hides_what_the_camera_sees(
    segments: list[tuple[str, np.ndarray, Any, Any]], library: list[ObjectModel]
) -> None:
    """The flat box (19 x 10 cm) posed on the view of the smaller one (12 x 7.5 cm) covers
    table the camera sees; the right model covers (almost) none."""
    by_name = {m.name: m for m in library}
    _, pts, seg, frame = _segment_of(segments, "flat_box_s1")
    shares = {}
    for name in ("flat_box_s1", "flat_box"):
        est = estimate_pose(by_name[name], pts, plane=seg.plane, frame=frame)
        assert est.T_camera_object is not None
        T = est.T_camera_object.matrix
        shares[name] = _hidden_share(by_name[name], T, frame, pts, 0.0037, 0.005)
    assert shares["flat_box_s1"] < 0.03 and shares["flat_box"] > 0.1, shares


def test_the_table_explains_its_own_pixels(
    segments: list[tuple[str, np.ndarray, Any, Any]], library: list[ObjectModel]
) -> None:
    """Table points added to a view raise the cost against the model alone (they miss it) but
    hardly the cost against model and table."""
    model = next(m for m in library if m.name == "box")
    _, pts, seg, frame = _segment_of(segments, "box")
    est = estimate_pose(model, pts, plane=seg.plane, frame=frame)
    assert est.T_camera_object is not None
    T = est.T_camera_object.matrix
    rng = np.random.default_rng(0)
    # table points in a ring around the object, on the plane, noisy along their rays
    ax = seg.plane.axes()
    ab = rng.uniform(-0.15, 0.15, (300, 2))
    ab = ab[np.linalg.norm(ab, axis=1) > 0.12]
    table = seg.plane.project(pts.mean(axis=0)) + ab @ ax[:, :2].T
    z = table[:, 2:]
    table *= 1.0 + rng.normal(0.0, 1.0, z.shape) * noise_sigma(z, 0.0037) / z

    def costs(view: np.ndarray) -> tuple[float, float]:
        sigma = noise_sigma(view[:, 2], 0.0037)
        scene = _scene_costs(model, view, T[None], sigma, seg.plane, 3.0)
        return ray_cost(model, view, T, sigma), float(scene[0])

    (rays0, scene0), (rays, scene) = costs(pts), costs(np.vstack([pts, table]))
    share = len(table) / (len(pts) + len(table))
    assert rays > rays0 + 0.8 * share * (1 - rays0), (rays0, rays, share)
    assert scene < scene0 + 0.25 * share, (scene0, scene, share)


def test_settled_poses_rest_on_the_plane(library: list[ObjectModel]) -> None:
    """A pose sunk 6 mm into the plane is lifted onto it; every slide and turn of the grid
    keeps the model touching it, and the unturned, unslid pose is the lifted one."""
    model = next(m for m in library if m.name == "can")
    n = np.array([0.0, -0.8, -0.6])
    plane = Plane(tuple(n), 1.2)  # n . p + 1.2 = 0: 1.2 m from the camera
    rest = _model_data(model).stable_poses(PoseConfig())[0]
    R = plane.axes()  # the plane's frame: x, y in it, z its normal
    T = np.eye(4)
    T[:3, :3] = R @ rest[:3, :3]
    T[:3, 3] = R @ rest[:3, 3] + 1.2 * -n - 0.006 * n  # on the plane, then 6 mm into it
    cfg = IdentifyConfig()
    grid = _settle_grid(model, T, plane, cfg)
    v = np.asarray(model.vertices)
    lows = [plane.height(v @ G[:3, :3].T + G[:3, 3]).min() for G in grid]
    np.testing.assert_allclose(lows, 0.0, atol=1e-9)
    lifted = T.copy()
    lifted[:3, 3] += 0.006 * n
    assert min(np.abs(G - lifted).max() for G in grid) < 1e-9
    shifts = [np.linalg.norm(G[:3, 3] - lifted[:3, 3]) for G in grid]
    assert max(shifts) <= cfg.settle_shift * np.sqrt(2) + 0.01  # the turns move it a little


def test_a_tilted_estimate_is_levelled_into_its_resting_pose(library: list[ObjectModel]) -> None:
    """An estimate tilted 3 deg out of a resting pose (turned about the normal too) is turned
    back into it, heading and centroid kept; one tilted 30 deg is left alone."""
    from mobigrasp.geometry.rotations import matrix_from_axis_angle

    model = next(m for m in library if m.name == "flat_box")
    plane = Plane((0.0, -0.8, -0.6), 1.2)
    axes = plane.axes()
    rests = _model_data(model).stable_poses(PoseConfig())
    R_rest = matrix_from_axis_angle(np.array([0.0, 0.0, 0.7])) @ rests[0][:3, :3]  # heading
    centroid = np.asarray(model.vertices).mean(axis=0)
    for tilt, levelled in ((3.0, True), (30.0, False)):
        R = axes @ matrix_from_axis_angle(np.radians(tilt) * np.array([1.0, 0.0, 0.0])) @ R_rest
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = -1.2 * plane.n + 0.02 * axes[:, 0]
        out = _levelled(model, T, plane, rests, 10.0)
        if not levelled:
            assert out is None
            continue
        assert out is not None
        np.testing.assert_allclose(out[:3, :3], axes @ R_rest, atol=1e-9)
        np.testing.assert_allclose(out[:3, :3] @ centroid + out[:3, 3], R @ centroid + T[:3, 3])


def test_a_puck_can_be_posed_on_its_rim() -> None:
    """The rim's 64 facet poses are each too unlikely (0.6 %) but 38 % together: one of them
    is among the resting poses; a box's poses are the individually likely ones, as before."""
    from mobigrasp.objects.primitives import thesis_object
    from mobigrasp.objects.shapes import shape_object

    puck = shape_object("puck")
    heights = []
    for T in _model_data(puck).stable_poses(PoseConfig()):
        z = (np.asarray(puck.vertices) @ T[:3, :3].T)[:, 2]
        heights.append(np.ptp(z))
    diameter = float(np.sort(puck.extents)[-1])
    assert min(abs(h - diameter) for h in heights) < 0.002, (heights, diameter)
    box = thesis_object("box")
    rest = box.rest_poses()
    cfg = PoseConfig()
    keep = np.flatnonzero(rest.prob >= cfg.min_stable_probability)[: cfg.max_stable_poses]
    np.testing.assert_array_equal(_model_data(box).stable_poses(cfg), rest.T[keep])


def test_scoring_is_a_checked_choice() -> None:
    assert IdentifyConfig().scoring == "scene"
    assert from_mapping(IdentifyConfig, {"scoring": "rays"}).scoring == "rays"
    with pytest.raises(ConfigError, match="scoring"):
        from_mapping(IdentifyConfig, {"scoring": "best"})
