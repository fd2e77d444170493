"""Frame sources: files on disk, live cameras (RealSense, ZED) and the simulation adapter.

Every source returns :class:`RGBDFrame`. Live cameras import their SDK lazily and say which
extra to install when it is missing. ROS bags live in :mod:`mobigrasp.perception.bags`.
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import PerceptionError
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.intrinsics import CameraIntrinsics

__all__ = [
    "FrameSource",
    "RealSenseSource",
    "ZedSource",
    "frame_from_sim",
    "load_frame",
    "save_frame",
]


class FrameSource(Protocol):
    """Anything that yields RGB-D frames."""

    def read(self) -> RGBDFrame: ...


def _read_image(path: Path, flags: int) -> NDArray[Any]:
    import cv2

    img = cv2.imread(str(path), flags)
    if img is None:
        raise PerceptionError(f"cannot read image {path} (missing or not an image)")
    return img


def load_frame(
    directory: str | Path,
    *,
    depth_scale: float | None = None,
    frame: str = "camera",
) -> RGBDFrame:
    """Load a frame folder: ``color.png`` (or .jpg), ``depth.png`` / ``depth.npy``, ``camera.json``.

    Args:
        directory: folder holding the three files.
        depth_scale: metres per depth unit of ``depth.png``; default the ``depth_scale_m`` of
            camera.json, else 0.001 (uint16 millimetres). ``depth.npy`` is float metres.
        frame: name of the camera frame.
    """
    import cv2

    d = Path(directory)
    if not d.is_dir():
        raise PerceptionError(f"frame folder {d} does not exist")
    intr = CameraIntrinsics.from_json(d / "camera.json")
    color = next((d / n for n in ("color.png", "color.jpg", "rgb.png") if (d / n).exists()), None)
    if color is None:
        raise PerceptionError(f"frame folder {d} has no color.png / color.jpg / rgb.png")
    bgr = _read_image(color, cv2.IMREAD_COLOR)
    rgb = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
    if (d / "depth.npy").exists():
        depth = np.load(d / "depth.npy", allow_pickle=False).astype(np.float32)
    elif (d / "depth.png").exists():
        raw = _read_image(d / "depth.png", cv2.IMREAD_UNCHANGED)
        if raw.ndim != 2 or raw.dtype != np.uint16:
            raise PerceptionError(
                f"{d / 'depth.png'} must be a single-channel uint16 image, got {raw.dtype} "
                f"{raw.shape}"
            )
        if depth_scale is None:
            import json

            depth_scale = float(
                json.loads((d / "camera.json").read_text()).get("depth_scale_m", 1e-3)
            )
        depth = raw.astype(np.float32) * np.float32(depth_scale)
    else:
        raise PerceptionError(f"frame folder {d} has no depth.png (uint16 mm) or depth.npy (m)")
    return RGBDFrame(rgb, depth, intr, frame)


def save_frame(frame: RGBDFrame, directory: str | Path) -> Path:
    """Write ``frame`` as color.png, depth.png (uint16 mm, 0 = none) and camera.json."""
    import json

    import cv2

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(d / "color.png"), cv2.cvtColor(np.asarray(frame.rgb), cv2.COLOR_RGB2BGR))
    mm = np.nan_to_num(np.asarray(frame.depth, dtype=np.float64) * 1000.0, nan=0.0)
    cv2.imwrite(str(d / "depth.png"), np.clip(np.round(mm), 0, 65535).astype(np.uint16))
    info = {
        **frame.intrinsics.to_dict(),
        "depth_scale_m": 0.001,
        "depth_encoding": "uint16 millimetres, 0 = no measurement",
    }
    (d / "camera.json").write_text(json.dumps(info, indent=2))
    return d


# --- simulation ------------------------------------------------------------------------------
def frame_from_sim(
    rgb: NDArray[Any],
    depth: NDArray[Any],
    K: NDArray[Any],
    *,
    frame: str = "camera",
    timestamp: float = 0.0,
) -> RGBDFrame:
    """Adapter from a simulated camera's render to an RGBDFrame.

    Args:
        rgb: (H, W, 3) uint8 colour.
        depth: (H, W) float [m] z-depth (NaN / 0 = no measurement).
        K: (3, 3) camera matrix [px].
    """
    rgb = np.asarray(rgb)
    intr = CameraIntrinsics.from_matrix(K, rgb.shape[1], rgb.shape[0])
    return RGBDFrame(rgb, np.asarray(depth, dtype=np.float32), intr, frame, timestamp)


# --- live cameras ----------------------------------------------------------------------------
def _import_sdk(module: str, extra: str, what: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise PerceptionError(
            f"the {what} source needs the '{module}' module, which is not installed; install it "
            f"with `pip install mobigrasp[{extra}]`"
            + (" (the ZED SDK ships pyzed: run its get_python_api.py)" if extra == "zed" else "")
        ) from e


class RealSenseSource:
    """An Intel RealSense camera via pyrealsense2 (extra ``realsense``), depth aligned to colour."""

    def __init__(
        self, width: int = 640, height: int = 480, fps: int = 30, frame: str = "camera"
    ) -> None:
        rs = _import_sdk("pyrealsense2", "realsense", "RealSense")
        self._rs = rs
        self.frame = frame
        self._pipe = rs.pipeline()
        cfg = rs.config()
        cfg.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        cfg.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        profile = self._pipe.start(cfg)
        self._scale = profile.get_device().first_depth_sensor().get_depth_scale()
        self._align = rs.align(rs.stream.color)
        vp = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = CameraIntrinsics(vp.fx, vp.fy, vp.ppx, vp.ppy, vp.width, vp.height)

    def read(self) -> RGBDFrame:
        frames = self._align.process(self._pipe.wait_for_frames())
        rgb = np.asanyarray(frames.get_color_frame().get_data())
        depth = np.asanyarray(frames.get_depth_frame().get_data()).astype(np.float32) * self._scale
        return RGBDFrame(rgb, depth, self.intrinsics, self.frame, time.time())

    def close(self) -> None:
        self._pipe.stop()


class ZedSource:
    """A Stereolabs ZED / ZED2 camera through pyzed (extra ``zed``), left image + depth [m]."""

    def __init__(self, resolution: str = "HD720", fps: int = 30, frame: str = "camera") -> None:
        sl = _import_sdk("pyzed.sl", "zed", "ZED")
        self._sl = sl
        self.frame = frame
        params = sl.InitParameters()
        params.camera_resolution = getattr(sl.RESOLUTION, resolution)
        params.camera_fps = fps
        params.coordinate_units = sl.UNIT.METER
        self._cam = sl.Camera()
        status = self._cam.open(params)
        if status != sl.ERROR_CODE.SUCCESS:
            raise PerceptionError(f"cannot open the ZED camera: {status}")
        calib = self._cam.get_camera_information().camera_configuration.calibration_parameters
        left = calib.left_cam
        res = self._cam.get_camera_information().camera_configuration.resolution
        self.intrinsics = CameraIntrinsics(
            left.fx, left.fy, left.cx, left.cy, res.width, res.height
        )
        self._image, self._depth = sl.Mat(), sl.Mat()

    def read(self) -> RGBDFrame:
        sl = self._sl
        if self._cam.grab() != sl.ERROR_CODE.SUCCESS:
            raise PerceptionError("the ZED camera did not deliver a frame")
        self._cam.retrieve_image(self._image, sl.VIEW.LEFT)
        self._cam.retrieve_measure(self._depth, sl.MEASURE.DEPTH)
        bgra = self._image.get_data()
        rgb = np.ascontiguousarray(bgra[:, :, [2, 1, 0]])
        return RGBDFrame(rgb, self._depth.get_data(), self.intrinsics, self.frame, time.time())

    def close(self) -> None:
        self._cam.close()
