"""Low objects (2-3 cm tall) on the table, 1.5 m from a simulated ZED2 (HD720, its depth noise,
DORA beside the table, shadows): found with a tight mask, and nothing found on the empty table
where the robot's arm crosses the table's height (views of bench/thin_segmentation.py)."""

from __future__ import annotations

import functools
import os
import warnings
from typing import Any

import numpy as np
import pytest

from mobigrasp.perception import (
    CameraIntrinsics,
    RGBDFrame,
    TabletopConfig,
    TabletopSegmenter,
    frame_from_sim,
)
from mobigrasp.perception.seg_metrics import best_ious

AREA = 150  # the pipeline's smallest segment at HD720
TABLE_LIKE = (0.67, 0.56, 0.42)  # a few Lab units from the table top's (0.72, 0.60, 0.45)
# (family, seed, camera position, camera target, object (x, y, yaw [deg])) [m], world frame
VIEWS = {
    "thin_tool": (
        "thin_tool", 0, (0.588, 0.386, 1.868), (-0.275, -0.142, 0.75), (-0.255, -0.151, -111.1)
    ),
    "thin_tool_handle": (  # its 2 cm handle's top edge is a depth step to the table behind
        "thin_tool", 107, (1.076, 0.181, 1.515), (-0.234, 0.123, 0.75), (-0.215, 0.192, 70.6)
    ),
    "thin_tool_far": (  # 2 m: its 1 cm head barely clears the noise
        "thin_tool", 117, (1.609, -0.284, 1.796), (-0.107, 0.029, 0.75), (-0.061, 0.057, 94.0)
    ),
    "flat_box": (
        "flat_box", 0, (0.556, 0.786, 1.73), (-0.308, -0.017, 0.75), (-0.238, -0.026, -94.5)
    ),
    "empty": (None, 1, (1.021, -0.488, 1.284), (0.165, -0.087, 0.75), None),
}  # fmt: skip


@functools.lru_cache(maxsize=10)
def _view(name: str, colour: tuple[float, float, float] | None = None):
    """(SimFrame, RGBDFrame, up in the camera frame) of a view; ``colour``: the object's RGB."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from mobigrasp.objects.shapes import shape_object
    from mobigrasp.sim import SceneConfig, SimWorld
    from mobigrasp.sim.camera import CameraConfig

    family, seed, position, target, place = VIEWS[name]
    models = [] if family is None else [shape_object(family, seed)]
    placements = {}
    for m in models:
        x, y, yaw = place
        c, s = np.cos(np.radians(yaw)), np.sin(np.radians(yaw))
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = [x, y, 0.751]
        placements[m.name] = T
    camera = CameraConfig(mode="1280x720", position=position, target=target)
    scene = SceneConfig(
        seed=seed,
        objects=tuple(placements),
        resting="upright",
        shadows=True,
        camera=camera,
        settle_time=0.3,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with SimWorld(scene, models, placements=placements) as world:
            if colour is not None:
                g = mujoco.mj_name2id(
                    world.model, mujoco.mjtObj.mjOBJ_GEOM, f"{models[0].name}/visual"
                )
                world.model.geom_rgba[g, :3] = colour
            sf = world.render()
    frame = frame_from_sim(sf.rgb, sf.depth, sf.intrinsics.K, frame="camera")
    up = sf.T_camera_world.matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
    return sf, frame, up


def _check(name: str, colour: tuple[float, float, float] | None = None, **cfg: Any) -> None:
    """The view's object has one segment of IoU >= 0.7, and no segment lies off it."""
    sf, frame, up = _view(name, colour)
    segments = TabletopSegmenter(TabletopConfig(min_area=AREA, **cfg), up=up).segment(frame)
    truth = {n: m for n, m in sf.masks.items() if n not in ("table", "robot")}
    assert len(truth) == 1 and next(iter(truth.values())).sum() > 300  # in view, unoccluded
    best = best_ious(truth, [s.mask for s in segments])
    assert min(best.values()) >= 0.7, best
    on_object = next(iter(truth.values()))
    assert all((s.mask & on_object).sum() >= 0.3 * s.area for s in segments), [
        (s.bbox, s.area) for s in segments
    ]


@pytest.mark.parametrize("name", ["thin_tool", "thin_tool_handle", "thin_tool_far"])
def test_a_thin_tool_one_and_a_half_to_two_metres_away_is_segmented(name: str) -> None:
    """At most 2 cm tall (its head 1-1.4 cm) in 0.8-1.5 cm of depth noise: the segmenter as it
    was (``low_objects = false``) reached IoU 0.63 in the first view and found no mask in the
    others."""
    _check(name)


def test_a_flat_box_of_the_tables_colour_is_carried_by_depth() -> None:
    _check("flat_box", TABLE_LIKE)


def test_a_thin_tool_of_the_tables_colour_needs_low_by_depth() -> None:
    """Lower than ``table_like_height`` and of the support's colour, the tool is depth noise by
    default (a stereo matcher's blobs on a plain table look the same); ``low_by_depth`` keeps
    it, as the simulation's uncorrelated noise allows."""
    _, frame, up = _view("thin_tool", TABLE_LIKE)
    assert TabletopSegmenter(TabletopConfig(min_area=AREA), up=up).segment(frame) == []
    _check("thin_tool", TABLE_LIKE, low_by_depth=True)


@pytest.mark.parametrize("low_by_depth", [False, True])
def test_the_empty_table_beside_the_robot_gives_no_segment(low_by_depth: bool) -> None:
    """The arm's links cross the table's height beside it and its wrist hangs by the table's
    edge, in shadow: none of it stands on the support (the segmenter as it was found the
    wrist)."""
    sf, frame, up = _view("empty")
    assert (sf.masks["robot"]).sum() > 20000  # the robot is in view
    cfg = TabletopConfig(min_area=AREA, low_by_depth=low_by_depth)
    assert TabletopSegmenter(cfg, up=up).segment(frame) == []


def _noisy_plane(sigma_z: float, tool: bool, seed: int = 0) -> tuple[RGBDFrame, np.ndarray]:
    """A table 1.5 m below a camera looking straight down, depth with uncorrelated noise of
    ``sigma_z`` [m], and on it (``tool``) a green 12 x 3 cm bar 1.2 cm tall; its true mask."""
    K = CameraIntrinsics(448.0, 448.0, 639.5, 359.5, 1280, 720)
    rng = np.random.default_rng(seed)
    depth = np.full((720, 1280), 1.5)
    rgb = np.empty((720, 1280, 3))
    rgb[:] = (184, 153, 115)  # the simulated table's brown
    truth = np.zeros((720, 1280), bool)
    if tool:  # 12 cm x 3 cm at 1.488 m: 36 x 9 px
        truth[340:349, 600:636] = True
        depth[truth] = 1.5 - 0.012
        rgb[truth] = (40, 160, 60)
    depth += rng.normal(0.0, sigma_z, depth.shape)
    rgb = np.clip(rgb + rng.normal(0, 3, rgb.shape), 0, 255).astype(np.uint8)
    return RGBDFrame(rgb, depth.astype(np.float32), K), truth


@pytest.mark.parametrize("sigma_z", [0.004, 0.01])
def test_the_height_threshold_follows_the_measured_noise(sigma_z: float) -> None:
    """A 1.2 cm bar in depth noise of about its height is found on averaged depth; the same
    noise alone gives nothing, and without ``low_objects`` the bar is not found."""
    seg = TabletopSegmenter(TabletopConfig(min_area=AREA), up=np.array([0.0, 0.0, -1.0]))
    frame, truth = _noisy_plane(sigma_z, tool=True)
    best = best_ious({"bar": truth}, [s.mask for s in seg.segment(frame)])
    assert best["bar"] >= 0.7, best
    assert seg.segment(_noisy_plane(sigma_z, tool=False, seed=1)[0]) == []
    before = TabletopConfig(min_area=AREA, low_objects=False, min_region_fraction=0.0)
    old = TabletopSegmenter(before, up=np.array([0.0, 0.0, -1.0])).segment(frame)
    assert best_ious({"bar": truth}, [s.mask for s in old])["bar"] < 0.5


def test_the_new_settings_are_checked() -> None:
    from mobigrasp.config import from_mapping
    from mobigrasp.errors import ConfigError

    with pytest.raises(ConfigError, match="noise_sigmas"):
        from_mapping(TabletopConfig, {"noise_sigmas": 0.5})
    with pytest.raises(ConfigError, match="edge_fraction"):
        from_mapping(TabletopConfig, {"edge_fraction": 1.0})
    assert from_mapping(TabletopConfig, {"low_objects": False}).low_objects is False
