"""Where the YCB meshes live: the one lookup used by ``build-defaults``, the demo and the
experiment.

The four YCB objects of the shared data (``ycb/meshes/<name>_textured.gltf`` with
``ycb/<name>.sdf``) are looked up in the folder given, else ``$MOBIGRASP_SHARED/data/ycb``, else
``<repo>/../shared/data/ycb``.
"""

from __future__ import annotations

import os
from pathlib import Path

from mobigrasp.errors import LibraryError

__all__ = ["YCB_OBJECTS", "ycb_dir", "ycb_mesh"]

YCB_OBJECTS = ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "006_mustard_bottle")
_REPO = Path(__file__).resolve().parents[3]


def _candidates(given: str | Path | None) -> list[Path]:
    if given is not None:
        return [Path(given)]
    shared = os.environ.get("MOBIGRASP_SHARED")
    roots = [Path(shared) / "data" / "ycb"] if shared else []
    roots.append(_REPO.parent / "shared" / "data" / "ycb")
    return roots


def _mesh_path(root: Path, name: str) -> Path:
    return root / "meshes" / f"{name}_textured.gltf"


def ycb_dir(given: str | Path | None = None) -> Path:
    """The YCB folder holding all of :data:`YCB_OBJECTS`; LibraryError says where it looked."""
    roots = _candidates(given)
    for r in roots:
        if all(_mesh_path(r, n).is_file() for n in YCB_OBJECTS):
            return r
    raise LibraryError(
        f"YCB meshes not found in {', '.join(map(str, roots))} (need meshes/"
        f"<name>_textured.gltf for {', '.join(YCB_OBJECTS)}); pass --ycb DIR or set "
        "MOBIGRASP_SHARED"
    )


def ycb_mesh(name: str, given: str | Path | None = None) -> Path:
    """The textured glTF of YCB object ``name``; LibraryError says where it looked."""
    roots = _candidates(given)
    for r in roots:
        if _mesh_path(r, name).is_file():
            return _mesh_path(r, name)
    raise LibraryError(
        f"no YCB mesh for {name!r} in {', '.join(map(str, roots))} (need "
        f"meshes/{name}_textured.gltf); pass --ycb DIR or set MOBIGRASP_SHARED"
    )
