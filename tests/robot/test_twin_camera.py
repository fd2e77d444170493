"""The twin's fixed camera over HTTP: frames and calibration as the cell's ``twin`` camera reads
them; the UR controller served beside it in the same twin; clear errors without a twin."""

from __future__ import annotations

import socket
from pathlib import Path

import numpy as np
import pytest
from ur_twin_helpers import loopback_address

from mobigrasp.errors import ConfigError, PerceptionError
from mobigrasp.perception import TwinCameraSource, read_twin_calibration


@pytest.mark.slow
def test_the_twin_serves_its_camera_and_its_ur_controller() -> None:
    from mobigrasp.sim import SceneConfig, SimWorld
    from mobigrasp.sim.camera import CameraConfig
    from mobigrasp.sim.twin import DigitalTwin

    scene = SceneConfig(objects=("bottle",), settle_time=0.2, camera=CameraConfig(mode="672x376"))
    world = SimWorld(scene)
    host = loopback_address()
    try:
        with DigitalTwin(world, host=host) as twin:
            info = twin.info()
            assert info["rtde"] and info["ports"]["rtde"] == 30004
            assert info["ports"]["dashboard"] == 29999 and info["ports"]["script30003"] == 30003
            with socket.create_connection((host, 30004), timeout=2.0):
                pass  # the controller listens on the twin's own address
            with TwinCameraSource(host, info["ports"]["camera"], timeout=30.0) as cam:
                f1, f2 = cam.read(), cam.read()
            assert f1.frame == "zed2" and f1.rgb.shape == (376, 672, 3) and f1.rgb.dtype == np.uint8
            assert f1.depth.dtype == np.float32 and f1.valid_fraction > 0.5
            assert f2.timestamp >= f1.timestamp  # simulation time, advancing
            cal = read_twin_calibration(host, info["ports"]["camera"])
            np.testing.assert_allclose(
                cal["T_world_camera"], world.T_world_camera.matrix, atol=1e-9
            )
            assert cal["child"] == "zed2" and cal["table_size"] == [1.2, 0.8, 0.75]
            # the arm the controller drives is the world's (joints read through the backend);
            # the twin steps the physics between the two reads, and the held arm settles by a
            # few micro-radians in that time
            assert twin.arm is not None
            np.testing.assert_allclose(twin.arm.joints(), world.robot.q, atol=1e-4)
            assert twin.healthy(), twin.error
    finally:
        world.close()


def test_no_twin_at_the_address_is_a_clear_perception_error() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # nothing listens there once closed
    with pytest.raises(PerceptionError, match=r"is `mobigrasp twin serve` running"):
        TwinCameraSource("127.0.0.1", port, timeout=1.0).read()
    with pytest.raises(PerceptionError, match=r"did not answer"):
        read_twin_calibration("127.0.0.1", port, timeout=1.0)


def test_a_twin_calibration_needs_the_twin_camera(tmp_path: Path) -> None:
    from mobigrasp.pipeline import load_cell_config

    text = (Path(__file__).resolve().parents[2] / "cells" / "twin.toml").read_text()
    bad = text.replace(
        'kind = "twin"\nhost = "127.0.0.2"\nport = 50100', 'kind = "folder"\npath = "."'
    )
    (tmp_path / "c.toml").write_text(bad)
    with pytest.raises(ConfigError, match=r"calibration\.source: 'twin' needs camera\.kind 'twin'"):
        load_cell_config(tmp_path / "c.toml")
