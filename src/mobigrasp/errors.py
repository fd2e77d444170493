"""One exception hierarchy: everything mobigrasp raises on purpose derives from MobigraspError.

Messages name the bad value and say what to do instead.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "FrameMismatchError",
    "GraspError",
    "InvalidMeshError",
    "LibraryError",
    "LocalizationError",
    "MobigraspError",
    "PerceptionError",
    "PlanningError",
    "SimulationError",
    "UnitsError",
    "UnknownFrameError",
    "UnknownObjectError",
]


class MobigraspError(Exception):
    """Base class of every error mobigrasp raises on purpose."""


class ConfigError(MobigraspError, ValueError):
    """A configuration key is unknown or its value is out of range."""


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


class PlanningError(MobigraspError):
    """No reachable, collision-free motion or grasp was found."""


class SimulationError(MobigraspError):
    """The simulation was asked for something it cannot do (unknown camera mode, bad scene, ...)."""
