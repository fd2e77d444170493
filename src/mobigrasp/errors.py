"""One exception hierarchy: everything mobigrasp raises on purpose derives from MobigraspError.

Messages name the bad value and say what to do instead.
"""

from __future__ import annotations

__all__ = [
    "CalibrationError",
    "CellError",
    "ConfigError",
    "DriverError",
    "EndOfStreamError",
    "FrameMismatchError",
    "GeometryError",
    "GraspError",
    "InvalidArgumentError",
    "InvalidMeshError",
    "LibraryError",
    "LocalizationError",
    "MobigraspError",
    "OutputError",
    "PerceptionError",
    "PlanningError",
    "RecordingError",
    "SafetyError",
    "SafetyStopError",
    "SimulationError",
    "StreamStallError",
    "UnitsError",
    "UnknownFrameError",
    "UnknownObjectError",
    "UntestedGraspsError",
]


class MobigraspError(Exception):
    """Base class of every error mobigrasp raises on purpose."""


class ConfigError(MobigraspError, ValueError):
    """A configuration key is unknown or its value is out of range."""


class InvalidArgumentError(MobigraspError, ValueError):
    """A value handed to a mobigrasp type or function in code has the wrong shape, type or range."""


class GeometryError(MobigraspError, ValueError):
    """An array is not the geometric thing it should be (not a rotation, wrong shape, NaN)."""


class CellError(MobigraspError):
    """A part of a cell (camera, arm, gripper, base) cannot be reached or used."""


class FrameMismatchError(MobigraspError, ValueError):
    """Two transforms were composed whose frame names do not match."""


class UnknownFrameError(MobigraspError, KeyError):
    """A frame name is not in the frame tree."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable.
        return str(self.args[0]) if self.args else ""


class InvalidMeshError(MobigraspError, ValueError):
    """A mesh file or mesh array cannot be used (empty, unreadable, NaN, degenerate)."""


class UnitsError(MobigraspError, ValueError):
    """A quantity looks like it is in the wrong unit (for example a mesh in millimetres)."""


class LibraryError(MobigraspError):
    """The object library on disk refused an operation (bad name, missing object, ...)."""


class UnknownObjectError(LibraryError, KeyError):
    """An object name is not in the library."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class GraspError(MobigraspError):
    """No grasp could be generated or used (object wider than the stroke, no candidates, ...)."""


class PerceptionError(MobigraspError):
    """An RGB-D frame or a perception stage cannot give a usable result."""


class LocalizationError(PerceptionError):
    """The robot could not be localised from its AprilTags."""


class EndOfStreamError(PerceptionError):
    """A frame source has no more frames (the end of a recording or of a folder, no loop)."""


class CalibrationError(PerceptionError):
    """A camera calibration was refused (no plane, plane too tilted, tag too far, ...)."""


class PlanningError(MobigraspError):
    """No reachable, collision-free motion or grasp was found."""


class SafetyError(PlanningError):
    """The safety envelope refused a command before it reached the robot; nothing moved."""


class SimulationError(MobigraspError):
    """The simulation was asked for something it cannot do (unknown camera mode, bad scene, ...)."""


class UntestedGraspsError(SimulationError):
    """Physics validation could not test some grasps (the object does not rest on the
    validation pedestal, is too heavy to try, a width is outside the stroke, the simulation went
    unstable): they carry no physics evidence and are stored as untested (NaN), not as failures."""


class OutputError(MobigraspError):
    """A result cannot be written: the folder is a file or not writable, or a write failed."""


class RecordingError(MobigraspError):
    """A run recording (MCAP) cannot be read or replayed: missing, truncated, corrupt, not a
    mobigrasp recording, or asked to do what a recording cannot (move a replayed robot)."""


class DriverError(MobigraspError):
    """A hardware driver failed: no answer, refused authorisation, a device error, a timeout,
    a handshake, or a command the robot refused."""


class SafetyStopError(DriverError):
    """A device is (or went) into a protective or emergency stop or tripped a safety switch;
    the motion was stopped.

    Attributes:
        safety_mode: the robot's safety mode when the stop was seen (vendor's number), if any.
    """

    def __init__(self, message: str, safety_mode: int | None = None) -> None:
        super().__init__(message)
        self.safety_mode = safety_mode


class StreamStallError(DriverError):
    """A robot's state stream stopped advancing (no new samples within the allowed time)."""
