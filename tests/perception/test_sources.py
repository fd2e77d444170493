"""Frame sources: folders and sequences played as a camera, RealSense recordings played by
librealsense (written by the tests through pyrealsense2's software device), the camera table of
a cell file."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from mobigrasp.errors import ConfigError, EndOfStreamError, PerceptionError
from mobigrasp.perception import (
    CameraIntrinsics,
    FolderSource,
    FrameSequenceSource,
    FrameSource,
    GravitySource,
    RealSenseSource,
    RGBDFrame,
    ZedSource,
    frame_folders,
    open_frame_source,
    save_frame,
)

K = CameraIntrinsics(60.0, 60.0, 39.5, 29.5, 80, 60)


def _frame(i: int, timestamp: float = 0.0) -> RGBDFrame:
    rng = np.random.default_rng(i)
    rgb = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    return RGBDFrame(rgb, np.full((60, 80), 0.5 + 0.1 * i, np.float32), K, "camera", timestamp)


def _write_folders(root: Path, n: int) -> Path:
    for i in range(n):  # names sort wrongly as text: frame_10 before frame_2
        save_frame(_frame(i), root / f"frame_{i * 8}")
    return root


def _index(f: RGBDFrame) -> int:
    return round((float(np.nanmedian(f.depth)) - 0.5) / 0.1)


def test_folder_of_frames_plays_in_natural_order_then_ends(tmp_path: Path) -> None:
    root = _write_folders(tmp_path, 3)
    assert [d.name for d in frame_folders(root)] == ["frame_0", "frame_8", "frame_16"]
    with FolderSource(root, fps=10.0, frame="zed2") as src:
        assert isinstance(src, FrameSource)
        frames = list(src)
        with pytest.raises(EndOfStreamError, match="loop off"):
            src.read()
    assert [_index(f) for f in frames] == [0, 1, 2]
    assert [f.timestamp for f in frames] == pytest.approx([0.0, 0.1, 0.2])
    assert all(f.frame == "zed2" for f in frames)
    assert np.array_equal(frames[1].rgb, _frame(1).rgb) and src.intrinsics == K
    with pytest.raises(PerceptionError, match="closed"):
        src.read()


def test_folder_loop_keeps_timestamps_increasing(tmp_path: Path) -> None:
    root = _write_folders(tmp_path, 2)
    info = json.loads((root / "frame_8" / "camera.json").read_text())
    (root / "frame_8" / "camera.json").write_text(json.dumps(info | {"timestamp": 0.5}))
    src = FolderSource(root, loop=True, fps=10.0)
    stamps = [src.read().timestamp for _ in range(5)]
    src.close()
    # own stamp 0.5 for the second frame; a pass lasts 0.5 + 0.1 s
    assert stamps == pytest.approx([0.0, 0.5, 0.6, 1.1, 1.2])


def test_one_frame_folder_repeated(tmp_path: Path) -> None:
    save_frame(_frame(3), tmp_path / "f")
    with FolderSource(tmp_path / "f", loop=True, fps=5.0) as src:
        frames = [src.read() for _ in range(3)]
    assert [_index(f) for f in frames] == [3, 3, 3]
    assert [f.timestamp for f in frames] == pytest.approx([0.0, 0.2, 0.4])
    (tmp_path / "empty").mkdir()
    with pytest.raises(PerceptionError, match="neither a frame folder"):
        FolderSource(tmp_path / "empty")


def test_frame_sequence_source_loops_with_its_own_timestamps() -> None:
    src = FrameSequenceSource([_frame(0, 1.0), _frame(1, 1.5)], loop=True, fps=10.0)
    assert len(src) == 2
    assert [src.read().timestamp for _ in range(4)] == pytest.approx([1.0, 1.5, 1.6, 2.1])
    with pytest.raises(PerceptionError, match="no frames"):
        FrameSequenceSource([])


# --- RealSense recordings ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[RGBDFrame]]:
    """A 4-frame RealSense recording (.db3) with an accelerometer, and the frames in it."""
    pytest.importorskip("pyrealsense2")
    from realsense_recording import write_recording

    frames = [_frame(i) for i in range(4)]
    depths = [np.round(f.depth * 1000).astype(np.uint16) for f in frames]
    path = tmp_path_factory.mktemp("rs") / "rec.db3"
    write_recording(path, K, [f.rgb for f in frames], depths, accel=(0.3, -9.8, 0.2))
    return path, frames


def test_realsense_recording_plays_back_aligned_frames(recording, tmp_path: Path) -> None:
    path, written = recording
    src = open_frame_source(
        {"kind": "realsense-bag", "path": path.name, "frame": "rs"}, base_dir=path.parent
    )
    with src:
        assert isinstance(src, FrameSource) and isinstance(src, GravitySource)
        assert src.intrinsics == K  # from the colour stream's profile
        frames = list(src)
        g = src.gravity_camera()  # type: ignore[attr-defined]
    # librealsense's syncer pairs colour and depth on the wall clock: the first frameset,
    # whose streams start unpaired, is often dropped, and on a loaded machine (CI: two test
    # workers on two cores) more are, as colour or depth alone; every frame that comes is whole
    assert 1 <= len(frames) <= len(written)
    assert [_index(f) for f in frames] == sorted({_index(f) for f in frames})  # in order, once
    for f in frames:
        i = _index(f)
        assert np.array_equal(f.rgb, written[i].rgb)  # colour is stored losslessly (PNG)
        # z16 times the sensor's depth scale; rs.align leaves a few rounding holes
        assert f.valid_fraction > 0.9
        assert np.allclose(f.depth[f.valid], written[i].depth[f.valid], atol=1e-6)
        assert f.frame == "rs" and f.intrinsics == K
    idx = np.array([_index(f) for f in frames])
    # each frame's time is its own (30 Hz): colour and depth of one instant, never mixed
    assert np.diff([f.timestamp for f in frames]) == pytest.approx(np.diff(idx) / 30)
    assert np.allclose(g, -np.array([0.3, -9.8, 0.2]) / np.linalg.norm([0.3, -9.8, 0.2]))


def test_realsense_recording_loops(recording) -> None:
    path, _ = recording
    with open_frame_source(
        {"kind": "realsense-bag", "path": str(path), "loop": True}, base_dir=Path("/")
    ) as src:
        frames = [src.read() for _ in range(7)]
    assert {_index(f) for f in frames} >= {1, 2, 3}
    assert np.all(np.diff([f.timestamp for f in frames]) > 0)  # still increasing on the next pass


def test_realsense_errors_name_the_problem(tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("pyrealsense2")
    bad = tmp_path / "rec.mp4"
    bad.write_bytes(b"")
    with pytest.raises(PerceptionError, match=r"\.bag and \.db3"):
        from mobigrasp.perception import RealSenseBagSource

        RealSenseBagSource(bad)
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag")
    with pytest.raises(PerceptionError, match="cannot play"):
        RealSenseBagSource(junk)
    with pytest.raises(PerceptionError, match="serial 000"):  # no camera on this machine
        RealSenseSource("000")


def test_missing_sdks_say_what_to_do(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # None in sys.modules: import fails
    with pytest.raises(PerceptionError, match=r"mobigrasp\[realsense\]"):
        RealSenseSource()
    monkeypatch.setitem(sys.modules, "pyzed", None)
    with pytest.raises(PerceptionError, match="ZED SDK") as e:
        ZedSource()
    assert "ROS bag" in str(e.value) and "SVO" in str(e.value) and "'folder'" in str(e.value)


# --- the camera table of a cell file ------------------------------------------------------------
def test_open_frame_source_folder_relative_to_the_cell(tmp_path: Path) -> None:
    _write_folders(tmp_path / "frames", 2)
    with open_frame_source(
        {"kind": "folder", "path": "frames", "loop": True, "fps": 5}, base_dir=tmp_path
    ) as src:
        assert [_index(src.read()) for _ in range(3)] == [0, 1, 0]


@pytest.mark.parametrize(
    "table, match",
    [
        ({}, "camera.kind is missing"),
        ({"kind": "kinect"}, r"camera.kind: 'kinect' is not one of folder, realsense"),
        ({"kind": "sim"}, "the cell builds"),
        ({"kind": "twin", "host": "127.0.0.1"}, "the cell builds"),
        ({"kind": "folder"}, "camera.path is missing"),
        ({"kind": "folder", "path": "nowhere"}, "camera.path: .*nowhere does not exist"),
        ({"kind": "folder", "path": ".", "serial": "1"}, r"camera.serial for camera kind 'fo"),
        ({"kind": "folder", "path": ".", "loop": "yes"}, "camera.loop = 'yes' must be true"),
        ({"kind": "folder", "path": ".", "fps": 0}, "camera.fps = 0 must be a positive"),
        ({"kind": "realsense", "width": 6.5}, "camera.width = 6.5 must be a positive integer"),
        ({"kind": "realsense", "serial": True}, "camera.serial = True"),
        ({"kind": "zed", "resolution": "4K"}, "camera.resolution = '4K' is not one of"),
        ({"kind": "zed", "serial": "1", "path": "."}, "exclude each other"),
        ({"kind": "zed", "serial": "cam1"}, "a ZED serial number is an integer"),
        ({"kind": "rosbag", "path": ".", "cloud_frame": "up"}, "camera.cloud_frame = 'up'"),
        ({"kind": "folder", "path": ".", "frame": ""}, "camera.frame = '' must be a non-empty"),
    ],
)
def test_open_frame_source_refuses_bad_tables(table: dict, match: str, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=match):
        open_frame_source(table, base_dir=tmp_path)


def test_open_frame_source_rosbag(tmp_path: Path) -> None:
    from test_bags import INTR, TOPICS, _scene, _write

    scenes = [_scene(0), _scene(1)]
    _write(tmp_path / "bag", False, scenes)
    table = {
        "kind": "rosbag",
        "path": "bag",
        "color_topic": TOPICS.color,
        "depth_topic": TOPICS.depth,
        "info_topic": TOPICS.info,
        "loop": True,
    }
    with open_frame_source(table, base_dir=tmp_path) as src:
        assert src.intrinsics == INTR
        got = [src.read() for _ in range(3)]
    assert [np.array_equal(f.rgb, scenes[i % 2][0]) for i, f in enumerate(got)] == [True] * 3
