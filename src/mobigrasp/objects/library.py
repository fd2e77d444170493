"""ObjectLibrary: the object library on disk, one folder per object (docs/object_library.md).

Layout under the root (default ``./objects``, or ``$MOBIGRASP_LIBRARY``)::

    <name>/object.toml          dimensions, mass, friction, symmetry, kind, provenance
    <name>/mesh.ply             the source model, object frame [m]
    <name>/surface.ply          surface points [m] + outward normals
    <name>/grasps_<gripper>.npz GraspSet arrays (+ their own provenance), one per gripper

Writes are atomic. A new object is written into a temp folder ``.tmp-<name>-<id>`` inside the
root and renamed into place; a grasp file goes through a temp file and ``os.replace``. A kill at
any moment leaves either the old state or the new one, plus at most a dot-folder or dot-file
that :meth:`ObjectLibrary.names` ignores and :meth:`ObjectLibrary.purge_temp` removes.
"""

from __future__ import annotations

import os
import re
import shutil
import tomllib
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mobigrasp._version import __version__
from mobigrasp.errors import FrameMismatchError, LibraryError, UnknownObjectError
from mobigrasp.objects.model import ObjectModel, PhysicalProperties, Symmetry
from mobigrasp.objects.store import (
    atomic_write_bytes,
    count_grasps,
    grasps_npz_bytes,
    mesh_ply_bytes,
    read_grasps,
    read_mesh_ply,
    read_surface_ply,
    slow_write_hook,
    surface_ply_bytes,
)

if TYPE_CHECKING:
    from mobigrasp.objects.thesis_io import GripperDepth


__all__ = ["FORMAT_VERSION", "LIBRARY_ENV", "ObjectLibrary", "check_name", "default_root"]

LIBRARY_ENV = "MOBIGRASP_LIBRARY"
FORMAT_VERSION = 1
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}$")
_TEMP_PREFIXES = (".tmp-", ".trash-")


def default_root() -> Path:
    """``$MOBIGRASP_LIBRARY`` when set, else ``./objects``."""
    return Path(os.environ.get(LIBRARY_ENV) or "objects")


def check_name(name: str, what: str = "object name") -> str:
    """``name`` when it is a safe folder name; LibraryError otherwise.

    Allowed: 1-100 characters of letters, digits, ``_ . + -``, starting with a letter or digit,
    without ``..`` (so no path separators, no hidden or parent folders).
    """
    if not isinstance(name, str) or not _NAME.match(name) or ".." in name:
        raise LibraryError(
            f"invalid {what} {name!r}: use 1-100 letters, digits, '_', '.', '+' or '-', starting "
            "with a letter or digit, with no path separators and no '..'"
        )
    return name


def _tomlable(value: Any) -> Any:
    """``value`` with numpy scalars/arrays, tuples and paths made TOML-friendly; None dropped."""
    if isinstance(value, dict):
        return {str(k): _tomlable(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_tomlable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


class ObjectLibrary:
    """The object library under ``root`` (default :func:`default_root`)."""

    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else default_root()

    def __repr__(self) -> str:
        return f"ObjectLibrary({str(self.root)!r})"

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and bool(_NAME.match(name)) and self._is_object(name)

    # --- listing -------------------------------------------------------------------------------
    def names(self) -> list[str]:
        """Sorted names of the complete objects (temp and trash folders are ignored)."""
        if not self.root.is_dir():
            return []
        return sorted(
            p.name
            for p in self.root.iterdir()
            if not p.name.startswith(".") and _NAME.match(p.name) and self._is_object(p.name)
        )

    def _is_object(self, name: str) -> bool:
        return (self.root / name / "object.toml").is_file()

    def path(self, name: str) -> Path:
        """The folder of object ``name`` (UnknownObjectError when it is not in the library)."""
        check_name(name)
        if not self._is_object(name):
            known = ", ".join(self.names()) or "none"
            raise UnknownObjectError(
                f"no object {name!r} in the library at {self.root}; known objects: {known}"
            )
        return self.root / name

    def grippers(self, name: str) -> dict[str, int]:
        """Gripper name -> number of stored grasps, for object ``name``."""
        folder = self.path(name)
        out = {}
        for p in sorted(folder.glob("grasps_*.npz")):
            out[p.stem[len("grasps_") :]] = count_grasps(p)
        return out

    # --- objects -------------------------------------------------------------------------------
    def add(self, model: ObjectModel, overwrite: bool = False) -> Path:
        """Store ``model`` atomically; returns its folder.

        Replacing an object (``overwrite=True``) drops its grasps: they belong to the old shape.
        """
        name = check_name(model.name)
        final = self.root / name
        if self._is_object(name) and not overwrite:
            raise LibraryError(
                f"object {name!r} already exists in {self.root}; remove it first or overwrite "
                "(--overwrite)"
            )
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = self.root / f".tmp-{name}-{uuid.uuid4().hex[:12]}"
        tmp.mkdir()
        try:
            (tmp / "mesh.ply").write_bytes(mesh_ply_bytes(model.vertices, model.faces))
            (tmp / "surface.ply").write_bytes(surface_ply_bytes(model.points, model.normals))
            slow_write_hook()
            (tmp / "object.toml").write_bytes(_toml_bytes(_describe(model)))
            for f in tmp.iterdir():
                with open(f, "rb") as fh:
                    os.fsync(fh.fileno())
            if final.exists():
                trash = self.root / f".trash-{name}-{uuid.uuid4().hex[:12]}"
                os.rename(final, trash)
                os.rename(tmp, final)
                shutil.rmtree(trash, ignore_errors=True)
            else:
                os.rename(tmp, final)
            _fsync_dir(self.root)
        except OSError as e:
            raise LibraryError(f"could not write object {name!r} into {self.root}: {e}") from e
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        return final

    def load(self, name: str) -> ObjectModel:
        """The stored ObjectModel ``name``."""
        folder = self.path(name)
        meta = self._toml(name)
        try:
            vertices, faces = read_mesh_ply(folder / meta["files"]["mesh"])
            points, normals = read_surface_ply(folder / meta["files"]["surface"])
            phys = meta["physical"]
            return ObjectModel(
                name=name,
                vertices=vertices,
                faces=faces,
                points=points,
                normals=normals,
                physical=PhysicalProperties(
                    mass=float(phys["mass"]),
                    friction=tuple(phys["friction"]),
                    center_of_mass=tuple(phys["center_of_mass"]),
                    inertia=tuple(tuple(r) for r in phys["inertia"]),
                    mass_source=str(phys["mass_source"]),
                ),
                symmetry=Symmetry.from_dict(meta["symmetry"]),
                kind=str(meta["kind"]),
                provenance=dict(meta.get("provenance", {})),
            )
        except (KeyError, TypeError, ValueError, OSError) as e:
            raise LibraryError(
                f"object {name!r} in {self.root} is unreadable ({e!r}); re-add it"
            ) from e

    def info(self, name: str) -> dict[str, Any]:
        """object.toml of ``name`` plus its folder and ``grasps`` (gripper -> count)."""
        meta = self._toml(name)
        meta["path"] = str(self.path(name).resolve())
        meta["grasps"] = self.grippers(name)
        return meta

    def remove(self, name: str) -> None:
        """Delete object ``name`` (renamed away first, so it disappears at once)."""
        folder = self.path(name)
        trash = self.root / f".trash-{name}-{uuid.uuid4().hex[:12]}"
        os.rename(folder, trash)
        shutil.rmtree(trash, ignore_errors=True)

    def purge_temp(self) -> list[str]:
        """Remove temp and trash folders and files left by interrupted writes; their names.

        Do not call it while another process writes to the library.
        """
        if not self.root.is_dir():
            return []
        tops = [p for p in self.root.iterdir() if p.name.startswith(_TEMP_PREFIXES)]
        inner = [
            f
            for d in self.root.iterdir()
            if d.is_dir() and not d.name.startswith(".")
            for f in d.glob(".*.tmp-*")
        ]
        for p in tops + inner:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink()
        return sorted(str(p.relative_to(self.root)) for p in tops + inner)

    def _toml(self, name: str) -> dict[str, Any]:
        path = self.path(name) / "object.toml"
        try:
            return tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise LibraryError(f"{path} is not valid TOML ({e}); re-add the object") from e

    # --- grasps --------------------------------------------------------------------------------
    def save_grasps(self, name: str, grasps: Any, provenance: dict[str, Any] | None = None) -> Path:
        """Store ``grasps`` (object frame) as ``grasps_<gripper>.npz``, replacing any before."""
        folder = self.path(name)
        gripper = check_name(grasps.gripper, "gripper name")
        if grasps.frame != "object":
            raise FrameMismatchError(
                f"grasps to store must be in the 'object' frame, these are in {grasps.frame!r}"
            )
        meta = {
            "mobigrasp": __version__,
            "object": name,
            "count": len(grasps),
            **_tomlable(provenance or {}),
        }
        path = folder / f"grasps_{gripper}.npz"
        atomic_write_bytes(path, grasps_npz_bytes(grasps, meta))
        return path

    def load_grasps(self, name: str, gripper: str = "rg6") -> Any:
        """The stored grasps of ``name`` for ``gripper`` (LibraryError lists the stored ones)."""
        return self.load_grasps_with_meta(name, gripper)[0]

    def load_grasps_with_meta(self, name: str, gripper: str = "rg6") -> tuple[Any, dict[str, Any]]:
        """The stored grasps and their provenance."""
        folder = self.path(name)
        path = folder / f"grasps_{check_name(gripper, 'gripper name')}.npz"
        if not path.is_file():
            have = ", ".join(self.grippers(name)) or "none"
            raise LibraryError(
                f"object {name!r} has no grasps for gripper {gripper!r} (stored: {have}); "
                f"run `mobigrasp objects grasps {name} --gripper {gripper}`"
            )
        return read_grasps(path)

    # --- thesis formats ------------------------------------------------------------------------
    def export_thesis(
        self, name: str, directory: str | Path, gripper: GripperDepth | None = None
    ) -> list[Path]:
        """Write ``point_cloud_<name>.txt`` and, with ``gripper`` (a ``ParallelJawGripper``)
        whose grasps are stored, ``grasps_<name>.txt``; returns the files written."""
        from mobigrasp.objects.thesis_io import write_thesis_grasps, write_thesis_points

        model = self.load(name)
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        written = [write_thesis_points(out / f"point_cloud_{name}.txt", model.points)]
        if gripper is not None and gripper.name in self.grippers(name):
            gs = self.load_grasps(name, gripper.name)
            written.append(write_thesis_grasps(out / f"grasps_{name}.txt", gs, gripper))
        return written

    def import_thesis(
        self,
        name: str,
        directory: str | Path,
        gripper: GripperDepth | None = None,
        *,
        mass: float | None = None,
        overwrite: bool = False,
    ) -> ObjectModel:
        """Add object ``name`` from ``<directory>/point_cloud_<name>.txt`` (required) and, with
        ``gripper``, its ``grasps_<name>.txt`` (GPD rows of that gripper) when present.

        The points are kept as given; mesh and normals come from
        :func:`mobigrasp.objects.builder.model_from_points`.
        """
        from mobigrasp.objects.builder import model_from_points
        from mobigrasp.objects.thesis_io import read_thesis_grasps, read_thesis_points

        check_name(name)
        folder = Path(directory)
        cloud_file = folder / f"point_cloud_{name}.txt"
        grasp_file = folder / f"grasps_{name}.txt"
        grasps = None
        if gripper is not None and grasp_file.is_file():
            grasps = read_thesis_grasps(grasp_file, gripper)
        source = {"file": str(cloud_file.resolve())}
        model = model_from_points(
            name,
            read_thesis_points(cloud_file),
            mass=mass,
            provenance={"generator": "thesis-import-1", "source": source},
        )
        self.add(model, overwrite=overwrite)
        if grasps is not None:
            prov = {"generator": "thesis-import-1", "source": str(grasp_file.resolve())}
            self.save_grasps(name, grasps, prov)
        return model


def _fsync_dir(path: Path) -> None:
    """Make a rename in ``path`` durable (a no-op where directories cannot be opened)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _describe(model: ObjectModel) -> dict[str, Any]:
    """The object.toml content of ``model``."""
    p = model.physical
    return _tomlable(
        {
            "format_version": FORMAT_VERSION,
            "name": model.name,
            "kind": model.kind,
            "dimensions": {
                "extents": model.extents,
                "bounds": model.bounds,
                "diameter": model.diameter,
                "vertices": len(model.vertices),
                "faces": len(model.faces),
                "surface_points": len(model.points),
            },
            "physical": {
                "mass": p.mass,
                "mass_source": p.mass_source,
                "friction": p.friction,
                "center_of_mass": p.center_of_mass,
                "inertia": p.inertia,
            },
            "symmetry": model.symmetry.to_dict(),
            "files": {"mesh": "mesh.ply", "surface": "surface.ply"},
            "provenance": {"mobigrasp": __version__, **model.provenance},
        }
    )


def _toml_bytes(data: dict[str, Any]) -> bytes:
    import tomli_w

    return tomli_w.dumps(data).encode("utf-8")
