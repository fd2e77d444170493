"""The ZED2-like camera: modes, OpenCV projection convention, depth noise model, masks."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.errors import SimulationError
from mobigrasp.objects.primitives import cuboid
from mobigrasp.sim import (
    CAMERA_MODES,
    CameraConfig,
    DepthNoiseConfig,
    SceneConfig,
    SimWorld,
    TableConfig,
    camera_mode,
    intrinsics_for_mode,
)


def test_unknown_mode_is_refused_listing_the_modes() -> None:
    with pytest.raises(SimulationError) as e:
        camera_mode("800x600")
    for mode in CAMERA_MODES:
        assert mode in str(e.value)
    with pytest.raises(SimulationError, match="1280x720"):
        CameraConfig(mode="4K")
    assert camera_mode("HD720") == (1280, 720)


def test_intrinsics_have_110_degree_horizontal_fov() -> None:
    for mode in CAMERA_MODES:
        K = intrinsics_for_mode(mode)
        hfov = 2 * np.degrees(np.arctan(K.width / 2 / K.fx))
        assert hfov == pytest.approx(110.0)
        assert K.fx == K.fy and K.cx == (K.width - 1) / 2


def test_projection_follows_opencv_convention() -> None:
    """A known point (the top-face centre of a box) lands on the predicted pixel."""
    box = cuboid(0.06, 0.06, 0.06, name="cube", mass=0.2)
    T = np.eye(4)
    T[:3, 3] = [0.25, 0.1, 0.75]  # off-centre on the table, so a flipped axis would show
    cfg = SceneConfig(objects=(), robot=False, camera=CameraConfig(mode="672x376"))
    with SimWorld(cfg, [box], placements={"cube": T}) as w:
        f = w.render()
        p_world = w.T_world_object("cube").transform_points([0.0, 0.0, 0.06])
        p_cam = f.T_camera_world.transform_points(p_world)
        assert p_cam[2] > 0
        u, v = f.intrinsics.project(p_cam)[0]
        iu, iv = round(u), round(v)
        assert f.instance_ids[iv, iu] == f.labels.index("cube") + 1
        assert f.depth_true[iv, iu] == pytest.approx(p_cam[2], abs=3e-3)
        ys, xs = np.nonzero(f.mask("cube"))
        assert abs(xs.mean() - u) < 6 and abs(ys.mean() - v) < 6
        # camera frame z points from the camera towards the scene, y down in the image
        R = f.T_camera_world.inverse().rotation
        assert R[2, 1] < 0  # image down (+y_cam) points downwards in the world


def test_depth_noise_matches_the_stereo_model() -> None:
    """Table top seen straight from above at z = 2 m: std of the noise = z^2 sigma_d / (f b)."""
    noise = DepthNoiseConfig(sigma_disparity_px=0.3, baseline=0.12)
    cam = CameraConfig(
        mode="672x376",
        position=(0.0, 0.0, 2.75),
        target=(0.0, 0.0, 0.0),
        up=(0.0, 1.0, 0.0),
        noise=noise,
    )
    cfg = SceneConfig(objects=(), robot=False, camera=cam, table=TableConfig(size=(3.0, 2.0)))
    with SimWorld(cfg) as w:
        f = w.render()
    K = f.intrinsics
    table = f.mask("table")
    np.testing.assert_allclose(f.depth_true[table], 2.0, atol=1e-3)
    err = (f.depth - f.depth_true)[table & np.isfinite(f.depth)]
    expected = 2.0**2 * noise.sigma_disparity_px / (K.fx * noise.baseline)
    assert err.size > 10000
    assert np.std(err) == pytest.approx(expected, rel=0.1)
    assert abs(np.mean(err)) < 0.1 * expected
    # the table's edge against the floor (a depth jump) is invalid
    edge = table & ~np.roll(table, 1, axis=1)
    assert np.all(np.isnan(f.depth[edge]))


def test_masks_and_ground_truth_poses(robot_world) -> None:
    f = robot_world.render(depth=False)
    assert f.rgb.shape == (376, 672, 3) and f.rgb.dtype == np.uint8
    assert f.mask("robot").sum() > 1000 and f.mask("table").sum() > 1000
    T_cb = f.T_camera_base
    assert T_cb is not None
    np.testing.assert_allclose(
        (f.T_camera_world @ robot_world.T_world_base).matrix, T_cb.matrix, atol=1e-9
    )
    with pytest.raises(SimulationError, match="no instance"):
        f.mask("mug")
