"""The thesis' text formats: ``point_cloud_<name>.txt`` and ``grasps_<name>.txt``.

- ``point_cloud_<name>.txt``: one point per row, ``x y z`` [m], object frame.
- ``grasps_<name>.txt``: one grasp per row as GPD writes them,
  ``x y z r11 r12 r13 r21 r22 r23 r31 r32 r33 width score``. The position is GPD's hand bottom
  (the palm centre), which lies ``finger_depth(width)`` of the gripper behind our grasp centre
  along the approach; the rotation is row-major with columns (approach, binormal, axis), which
  are our grasp frame's x, y, z. ``score`` is the quality.

Numbers are written with ``%.17g`` (round-trip precision), so export then import reproduces
poses to floating-point rounding.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import InvalidMeshError, LibraryError
from mobigrasp.grasping.gpd_format import gpd_rows_from_grasps, grasps_from_gpd_rows
from mobigrasp.grasping.gripper import ParallelJawGripper

# What the thesis formats need of a gripper: its name and its width -> finger depth curve.
GripperDepth = ParallelJawGripper


__all__ = [
    "GripperDepth",
    "gpd_rows_from_grasps",
    "grasps_from_gpd_rows",
    "read_thesis_grasps",
    "read_thesis_points",
    "write_thesis_grasps",
    "write_thesis_points",
]

_FMT = "%.17g"


def write_thesis_points(path: str | Path, points: NDArray[np.float64]) -> Path:
    """Write ``points`` (N, 3) [m] as ``x y z`` rows."""
    path = Path(path)
    np.savetxt(path, np.asarray(points, dtype=float).reshape(-1, 3), fmt=_FMT)
    return path


def write_thesis_grasps(path: str | Path, grasps: Any, gripper: GripperDepth) -> Path:
    """Write ``grasps`` as GPD rows (see the module docstring)."""
    path = Path(path)
    np.savetxt(path, gpd_rows_from_grasps(grasps, gripper), fmt=_FMT)
    return path


def _read_rows(path: Path, cols: int, what: str) -> NDArray[np.float64]:
    if not path.is_file():
        raise LibraryError(f"{what} file {path} does not exist")
    try:
        rows = np.loadtxt(path, dtype=float, ndmin=2)
    except ValueError as e:
        raise InvalidMeshError(f"{path.name} is not a table of numbers: {e}") from e
    if rows.size == 0:
        return np.zeros((0, cols))
    if rows.shape[1] != cols:
        raise InvalidMeshError(
            f"{path.name} has {rows.shape[1]} columns per row; {what} has {cols}"
        )
    if not np.all(np.isfinite(rows)):
        raise InvalidMeshError(f"{path.name} holds NaN or infinite numbers")
    return rows


def read_thesis_points(path: str | Path) -> NDArray[np.float64]:
    """Read a ``point_cloud_<name>.txt``: (N, 3) float64 [m]."""
    pts = _read_rows(Path(path), 3, "a point cloud")
    if len(pts) < 4:
        raise InvalidMeshError(f"{Path(path).name} holds {len(pts)} points; an object needs more")
    return pts


def read_thesis_grasps(path: str | Path, gripper: GripperDepth) -> Any:
    """Read a ``grasps_<name>.txt`` of ``gripper`` into a GraspSet in the object frame."""
    return grasps_from_gpd_rows(_read_rows(Path(path), 14, "a GPD grasp row"), gripper)
