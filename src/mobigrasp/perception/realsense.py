"""Intel RealSense cameras through pyrealsense2 (extra ``realsense``): live and recorded.

Both sources run a librealsense pipeline and align depth to the colour image (``rs.align``), so
frames are registered RGB-D in the colour camera's optical frame (OpenCV axes). Intrinsics come
from the colour stream's profile (distortion coefficients are ignored: D400 colour streams are
near-pinhole), the depth scale from the depth sensor. When the camera has an accelerometer
(D435i, D455) and its stream is on, :meth:`gravity_camera` gives gravity in the colour frame.

Recordings: librealsense plays ``.bag`` files (ROS 1, as the RealSense Viewer wrote them before
librealsense 2.57) and ``.db3`` files (ROS 2 sqlite, what its recorder writes since), both
through ``rs.config.enable_device_from_file``; playback is non-realtime by default (every frame,
as fast as it is read). librealsense's syncer may drop the first frameset of a recording (its
streams start unpaired), so a recording of N frames can read as N - 1; ``rs.align`` leaves a
few rounding holes (NaN depth) even between cameras that share their intrinsics.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import EndOfStreamError, PerceptionError
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.frame_source import FrameSourceBase, import_sdk
from mobigrasp.perception.intrinsics import CameraIntrinsics

__all__ = ["BAG_SUFFIXES", "RealSenseBagSource", "RealSenseSource"]

#: file suffixes librealsense plays back
BAG_SUFFIXES = (".bag", ".db3")
_POLL_MS = 100


def _rs() -> Any:
    return import_sdk(
        "pyrealsense2", "RealSense", "install it with `pip install mobigrasp[realsense]`"
    )


def _rgb(color: Any, rs: Any) -> NDArray[np.uint8]:
    """(H, W, 3) uint8 RGB of a colour frame in rgb8, bgr8, rgba8, bgra8 or yuyv."""
    data = np.asanyarray(color.get_data())
    fmt = color.get_profile().format()
    if fmt == rs.format.rgb8:
        return np.array(data, dtype=np.uint8)
    if fmt in (rs.format.bgr8, rs.format.bgra8):
        return np.ascontiguousarray(data[:, :, [2, 1, 0]])
    if fmt == rs.format.rgba8:
        return np.ascontiguousarray(data[:, :, :3])
    if fmt == rs.format.yuyv:
        import cv2

        return np.asarray(cv2.cvtColor(data, cv2.COLOR_YUV2RGB_YUYV), dtype=np.uint8)
    raise PerceptionError(
        f"RealSense colour format {fmt} is not supported; record rgb8, bgr8, rgba8 or yuyv"
    )


def _accel_rotation(accel: Any, depth: Any, color: Any) -> NDArray[np.float64]:
    """(3, 3) rotation from the accelerometer's axes into the colour frame: its extrinsics
    when the device (or recording) has them, else those of the depth sensor, whose axes the
    D400 IMU shares (librealsense's recorder writes no extrinsics for motion streams)."""
    try:
        ext = accel.get_extrinsics_to(color)
    except RuntimeError:
        ext = depth.get_extrinsics_to(color)
    return np.reshape(np.asarray(ext.rotation, float), (3, 3), order="F")  # column-major


class _RealSensePipeline(FrameSourceBase):
    """A started pipeline: aligned frames, intrinsics, depth scale and accelerometer samples."""

    def _start(self, rs: Any, config: Any, frame: str, timeout_s: float) -> Any:
        self._rs, self.frame, self._timeout_s = rs, frame, float(timeout_s)
        self._pipe = rs.pipeline()
        profile = self._pipe.start(config)
        self._started = True
        device = profile.get_device()
        self._scale = float(device.first_depth_sensor().get_depth_scale())
        color = profile.get_stream(rs.stream.color)
        vp = color.as_video_stream_profile().get_intrinsics()
        self._intrinsics = CameraIntrinsics(vp.fx, vp.fy, vp.ppx, vp.ppy, vp.width, vp.height)
        self._align = rs.align(rs.stream.color)
        self._accel_sum = np.zeros(3)
        self._accel_n = 0
        self._R_color_accel: NDArray[np.float64] | None = None
        accel = [s for s in profile.get_streams() if s.stream_type() == rs.stream.accel]
        if accel:
            self._R_color_accel = _accel_rotation(
                accel[0], profile.get_stream(rs.stream.depth), color
            )
        return device

    def _ended(self) -> bool:
        return False

    def _read(self) -> RGBDFrame:
        rs = self._rs
        deadline = time.monotonic() + self._timeout_s
        while True:
            ok, fs = self._pipe.try_wait_for_frames(_POLL_MS)
            if ok:
                self._take_motion(fs)
                if fs.get_depth_frame() and fs.get_color_frame():
                    break
            elif self._ended():
                raise EndOfStreamError(f"{self._what()} has no more frames")
            if time.monotonic() > deadline:
                raise PerceptionError(
                    f"{self._what()} delivered no colour + depth frame in {self._timeout_s:g} s: "
                    "are both streams on (and the cable USB 3)?"
                )
        aligned = self._align.process(fs)
        depth = np.asanyarray(aligned.get_depth_frame().get_data())
        return RGBDFrame(
            _rgb(aligned.get_color_frame(), rs),
            depth.astype(np.float32) * np.float32(self._scale),
            self._intrinsics,  # type: ignore[arg-type]
            self.frame,
            self._stamp(float(fs.get_timestamp()) * 1e-3),
        )

    def _stamp(self, t: float) -> float:
        """The frame's timestamp [s] from the device's (a loop's pass shifts it)."""
        return t

    def _take_motion(self, frames: Any) -> None:
        rs = self._rs
        for f in frames:
            if f.is_motion_frame() and f.get_profile().stream_type() == rs.stream.accel:
                a = f.as_motion_frame().get_motion_data()
                self._accel_sum += (a.x, a.y, a.z)
                self._accel_n += 1

    def gravity_camera(self) -> NDArray[np.float64] | None:
        """(3,) unit gravity in the colour camera frame from the mean accelerometer sample
        (which measures the reaction to gravity, so gravity is its opposite); None without
        an accelerometer stream or before its first sample."""
        if self._R_color_accel is None or self._accel_n == 0:
            return None
        g = -self._R_color_accel @ (self._accel_sum / self._accel_n)
        norm = float(np.linalg.norm(g))
        return g / norm if norm > 1e-6 else None

    def _what(self) -> str:
        return type(self).__name__

    def _close(self) -> None:
        if getattr(self, "_started", False):
            self._started = False
            self._before_stop()
            # the align block keeps its last frames: freed before the pipeline stops, not after
            # it (into a stopped sensor's pool)
            self._align = None
            self._pipe.stop()

    def _before_stop(self) -> None:
        """Quiet the device before the pipeline stops (nothing to do on a live camera)."""


class RealSenseSource(_RealSensePipeline):
    """A live RealSense camera, depth aligned to colour.

    Args:
        serial: the camera's serial number (default: the first camera connected).
        width, height, fps: the colour and depth stream mode [px, px, Hz].
        imu: also stream the accelerometer (D435i, D455), for :meth:`gravity_camera`.
        frame: name of the camera frame of the frames.
        timeout_s: [s] longest wait for a frame.
    """

    def __init__(
        self,
        serial: str | None = None,
        *,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        imu: bool = False,
        frame: str = "camera",
        timeout_s: float = 5.0,
    ) -> None:
        rs = _rs()
        connected = [d.get_info(rs.camera_info.serial_number) for d in rs.context().devices]
        if serial is None and not connected:
            raise PerceptionError("no RealSense camera is connected: check the USB 3 cable")
        if serial is not None and str(serial) not in connected:
            raise PerceptionError(
                f"no RealSense camera with serial {serial} is connected; connected: "
                f"{', '.join(connected) or 'none'}"
            )
        self.serial = str(serial) if serial is not None else connected[0]
        cfg = rs.config()
        cfg.enable_device(self.serial)
        cfg.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        cfg.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        if imu:
            cfg.enable_stream(rs.stream.accel)
        try:
            self._start(rs, cfg, frame, timeout_s)
        except RuntimeError as e:
            raise PerceptionError(
                f"cannot start RealSense {self.serial} at {width}x{height} @ {fps} Hz"
                f"{' with the accelerometer' if imu else ''}: {e}"
            ) from e

    def _what(self) -> str:
        return f"RealSense {self.serial}"


class RealSenseBagSource(_RealSensePipeline):
    """A RealSense recording (``.bag`` or ``.db3``) played by librealsense, depth aligned.

    Args:
        path: the recording.
        loop: play it again from the start at its end (else EndOfStreamError), the timestamps
            still increasing.
        realtime: pace playback by the recorded timestamps (frames may be skipped when reading
            is slow); by default every frame is played, as fast as it is read.
        frame: name of the camera frame of the frames.
        timeout_s: [s] longest wait for a frame.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        loop: bool = False,
        realtime: bool = False,
        frame: str = "camera",
        timeout_s: float = 5.0,
    ) -> None:
        self.path = Path(path)
        if self.path.suffix not in BAG_SUFFIXES:
            raise PerceptionError(
                f"{self.path} is not a RealSense recording: librealsense plays "
                f"{' and '.join(BAG_SUFFIXES)} files"
            )
        if not self.path.is_file():
            raise PerceptionError(f"RealSense recording {self.path} does not exist")
        self._loop, self._realtime = bool(loop), bool(realtime)
        self._offset, self._last_t, self._dt = 0.0, -np.inf, 1.0 / 30.0
        self._rebase = False
        self._open(frame, timeout_s)

    def _open(self, frame: str, timeout_s: float) -> None:
        # played once, always: librealsense's own repeat restarts the playback from a callback
        # that the pipeline leaves on the device, and a test worker crashed when the two were
        # freed; a loop here opens the recording again at its end
        rs = _rs()
        cfg = rs.config()
        cfg.enable_device_from_file(str(self.path), repeat_playback=False)
        try:
            device = self._start(rs, cfg, frame, timeout_s)
        except RuntimeError as e:
            raise PerceptionError(
                f"librealsense cannot play {self.path} (it needs a colour and a depth stream): {e}"
            ) from e
        self._playback = device.as_playback()
        self._playback.set_real_time(self._realtime)

    def _read(self) -> RGBDFrame:
        try:
            return super()._read()
        except EndOfStreamError:
            if not self._loop:
                raise
        self._close()
        self._open(self.frame, self._timeout_s)
        self._rebase = True
        return super()._read()  # a recording that plays nothing ends the loop

    def _stamp(self, t: float) -> float:
        if self._rebase:  # the next pass goes on one frame interval after the last frame
            self._offset = self._last_t + self._dt - t
            self._rebase = False
        t += self._offset
        if np.isfinite(self._last_t) and t > self._last_t:
            self._dt = t - self._last_t
        self._last_t = t
        return t

    def _ended(self) -> bool:
        return bool(self._playback.current_status() == self._rs.playback_status.stopped)

    def _before_stop(self) -> None:
        # the playback thread may still be delivering while the pipeline stops: paused, it
        # delivers nothing
        if self._playback.current_status() == self._rs.playback_status.playing:
            self._playback.pause()

    def _what(self) -> str:
        return f"RealSense recording {self.path}"
