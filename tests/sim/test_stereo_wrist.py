"""Optional cameras: true stereo depth (StereoSGBM) and the wrist camera; real-time stepping."""

from __future__ import annotations

import time

import numpy as np
import pytest

from mobigrasp.errors import SimulationError
from mobigrasp.sim import CameraConfig, SceneConfig, SimWorld


def test_stereo_depth_matches_the_true_depth_where_it_matches() -> None:
    cam = CameraConfig(mode="672x376", depth_source="stereo")
    with SimWorld(SceneConfig(objects=(), camera=cam)) as w:
        f = w.render(segmentation=False)
        T_left = w.T_world_camera
        right = w.camera_pose("zed2_right")
    # the right eye sits one baseline along the left eye's x, same orientation
    offset = T_left.inverse().transform_points(right.translation)
    np.testing.assert_allclose(offset, [cam.noise.baseline, 0, 0], atol=1e-9)
    np.testing.assert_allclose(T_left.rotation, right.rotation, atol=1e-9)
    valid = np.isfinite(f.depth)
    assert valid.mean() > 0.4
    rel = np.abs(f.depth[valid] - f.depth_true[valid]) / f.depth_true[valid]
    assert np.median(rel) < 0.02


def test_wrist_camera_rides_on_the_flange(robot_world) -> None:
    w = robot_world
    f0 = w.render(camera="wrist", depth=False)
    assert f0.camera == "wrist" and f0.rgb.shape == (376, 672, 3)
    T0 = f0.T_camera_world.inverse().matrix
    T_flange0 = w.T_world_body("flange").matrix
    robot = w.robot
    q0 = robot.q
    q1 = q0 + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.4])
    robot.execute_trajectory([0.0, 1.0], [q0, q1])
    T1 = w.render(camera="wrist", depth=False).T_camera_world.inverse().matrix
    T_flange1 = w.T_world_body("flange").matrix
    # the camera's pose in the flange frame does not change when the arm moves
    np.testing.assert_allclose(
        np.linalg.inv(T_flange0) @ T0, np.linalg.inv(T_flange1) @ T1, atol=1e-6
    )
    assert np.linalg.norm(T1[:3, 3] - T0[:3, 3]) > 0.05
    with pytest.raises(SimulationError, match="cameras"):
        w.render(camera="ceiling")


def test_realtime_stepping_keeps_pace_with_the_wall_clock() -> None:
    with SimWorld(SceneConfig(objects=(), robot=False), realtime=True) as w:
        t0 = time.perf_counter()
        w.step(int(0.3 / w.dt))
        wall = time.perf_counter() - t0
    assert wall >= 0.29
