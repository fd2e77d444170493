"""Low-level file formats and atomic-write helpers of the object library.

- ``surface.ply``: binary little-endian PLY, one ``vertex`` element with double ``x y z nx ny
  nz`` (points [m] and unit outward normals, object frame); Open3D and trimesh read it.
- ``mesh.ply``: binary little-endian PLY of the mesh: double ``x y z`` vertices [m] and
  ``uchar int`` triangle lists, counter-clockwise seen from outside (trimesh reads it).
- ``grasps_<gripper>.npz``: the GraspSet arrays plus ``gripper``, ``frame`` and ``meta`` (a JSON
  string with provenance), all plain arrays: loaded with ``allow_pickle=False``.
"""

from __future__ import annotations

import io
import json
import os
import time
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import LibraryError

if TYPE_CHECKING:
    from mobigrasp.grasping.grasp_set import GraspSet


__all__ = [
    "atomic_write_bytes",
    "count_grasps",
    "grasps_npz_bytes",
    "read_grasps",
    "read_surface_ply",
    "slow_write_hook",
    "surface_ply_bytes",
]

_PROPS = ("x", "y", "z", "nx", "ny", "nz")
SLOW_WRITE_ENV = "MOBIGRASP_TEST_SLOW_WRITE"


def slow_write_hook() -> None:
    """Sleep ``$MOBIGRASP_TEST_SLOW_WRITE`` seconds (tests use it to kill a write midway)."""
    delay = os.environ.get(SLOW_WRITE_ENV)
    if delay:
        time.sleep(float(delay))


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temp file in the same folder and ``os.replace``."""
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:12]}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        slow_write_hook()
        os.replace(tmp, path)
    except OSError as e:
        raise LibraryError(f"could not write {path}: {e}") from e
    finally:
        if tmp.exists():
            tmp.unlink()


def surface_ply_bytes(points: NDArray[np.float64], normals: NDArray[np.float64]) -> bytes:
    """``surface.ply`` content for points (N, 3) [m] and normals (N, 3)."""
    arr = np.ascontiguousarray(np.hstack([points, normals]), dtype="<f8")
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        "comment mobigrasp surface cloud: points [m] and outward unit normals, object frame\n"
        f"element vertex {len(arr)}\n"
        + "".join(f"property double {p}\n" for p in _PROPS)
        + "end_header\n"
    )
    return header.encode("ascii") + arr.tobytes()


def mesh_ply_bytes(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> bytes:
    """``mesh.ply`` content: vertices (V, 3) [m] in double precision, triangles (F, 3)."""
    v = np.ascontiguousarray(vertices, dtype="<f8")
    f = np.asarray(faces)
    if len(v) >= 2**31:
        raise LibraryError(f"mesh has {len(v)} vertices; PLY int indices stop at 2^31")
    rows = np.zeros(len(f), dtype=[("n", "u1"), ("idx", "<i4", (3,))])
    rows["n"] = 3
    rows["idx"] = f
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        "comment mobigrasp object mesh [m], object frame\n"
        f"element vertex {len(v)}\n"
        "property double x\nproperty double y\nproperty double z\n"
        f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    return header.encode("ascii") + v.tobytes() + rows.tobytes()


def read_mesh_ply(path: Path) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices (V, 3) [m] and faces (F, 3) from a ``mesh.ply``.

    The layout this module writes is read directly; any other PLY (a hand-placed file, another
    precision) through trimesh.
    """
    data = path.read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise LibraryError(f"{path} is not a PLY file; re-add the object")
    lines = data[:end].decode("ascii", "replace").splitlines()
    counts = {ln.split()[1]: int(ln.split()[2]) for ln in lines if ln.startswith("element ")}
    ours = [ln for ln in lines if ln.startswith(("property", "element", "format"))] == [
        "format binary_little_endian 1.0",
        f"element vertex {counts.get('vertex')}",
        "property double x",
        "property double y",
        "property double z",
        f"element face {counts.get('face')}",
        "property list uchar int vertex_indices",
    ]
    if not ours:
        return _read_mesh_trimesh(path)
    nv, nf = counts["vertex"], counts["face"]
    body = data[end + len(b"end_header\n") :]
    if len(body) != nv * 24 + nf * 13:
        raise LibraryError(f"{path} is truncated: {len(body)} bytes for {nv} vertices, {nf} faces")
    v = np.frombuffer(body[: nv * 24], dtype="<f8").reshape(nv, 3).astype(np.float64)
    rows = np.frombuffer(body[nv * 24 :], dtype=[("n", "u1"), ("idx", "<i4", (3,))])
    if np.any(rows["n"] != 3):
        raise LibraryError(f"{path} holds non-triangle faces")
    return v, rows["idx"].astype(np.int64)


def _read_mesh_trimesh(path: Path) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    import trimesh

    try:
        mesh: Any = trimesh.load(str(path), process=False, force="mesh")
    except Exception as e:  # trimesh raises many types for broken files
        raise LibraryError(f"{path} is not a readable mesh ({e}); re-add the object") from e
    if len(mesh.faces) == 0:
        raise LibraryError(f"{path} holds no triangles; re-add the object")
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def read_surface_ply(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points (N, 3) [m] and normals (N, 3) from a ``surface.ply`` written by this module."""
    data = path.read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise LibraryError(f"{path} is not a PLY file; rebuild the object")
    lines = data[:end].decode("ascii", "replace").splitlines()
    n = next((int(ln.split()[2]) for ln in lines if ln.startswith("element vertex")), -1)
    props = [ln.split()[2] for ln in lines if ln.startswith("property double")]
    if "format binary_little_endian 1.0" not in lines or tuple(props) != _PROPS or n < 0:
        raise LibraryError(f"{path} is not a mobigrasp surface cloud (double x y z nx ny nz)")
    body = data[end + len(b"end_header\n") :]
    if len(body) != n * 48:
        raise LibraryError(f"{path} is truncated: {len(body)} bytes for {n} points")
    arr = np.frombuffer(body, dtype="<f8").reshape(n, 6).astype(np.float64)
    return arr[:, :3].copy(), arr[:, 3:].copy()


def make_grasp_set(
    poses: Any, widths: Any, quality: Any, sim_success: Any, gripper: str, frame: str
) -> GraspSet:
    """A ``GraspSet``: the one place the object layer touches the grasping layer's type.

    The library stores and returns grasp sets, so it needs ``GraspSet`` (a leaf module that
    imports only geometry). It is imported here, when grasps are read, because grasping
    imports objects at import time.
    """
    from mobigrasp.grasping.grasp_set import GraspSet

    return GraspSet(poses, widths, quality, sim_success, gripper, frame)


def grasps_npz_bytes(grasps: GraspSet, meta: dict[str, Any]) -> bytes:
    """``grasps_<gripper>.npz`` content: the GraspSet arrays and a JSON ``meta`` string."""
    buf = io.BytesIO()
    arrays: dict[str, Any] = dict(grasps.to_arrays())
    arrays.update(
        gripper=np.array(grasps.gripper),
        frame=np.array(grasps.frame),
        meta=np.array(json.dumps(meta, sort_keys=True)),
    )
    np.savez(buf, **arrays)
    return buf.getvalue()


def read_grasps(path: Path) -> tuple[GraspSet, dict[str, Any]]:
    """The GraspSet and its meta from a ``grasps_<gripper>.npz`` (no pickles)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            gs = make_grasp_set(
                z["poses"],
                z["widths"],
                z["quality"],
                z["sim_success"],
                str(z["gripper"]),
                str(z["frame"]),
            )
            meta = json.loads(str(z["meta"])) if "meta" in z.files else {}
    except (OSError, KeyError, ValueError) as e:
        raise LibraryError(
            f"{path} is not a readable grasp file ({e}); regenerate the grasps"
        ) from e
    return gs, meta


def count_grasps(path: Path) -> int:
    """Number of grasps in a grasp file, reading only its ``widths`` array."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return int(z["widths"].shape[0])
    except (OSError, KeyError, ValueError) as e:
        raise LibraryError(f"{path} is not a readable grasp file ({e})") from e
