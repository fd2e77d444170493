"""Helpers for the object tests: library snapshots and small meshes written to files."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np


def snapshot(root: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file (and folder marker) under ``root``."""
    if not root.exists():
        return {}
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    """A minimal OBJ file (1-based faces)."""
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in np.asarray(vertices)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces)]
    path.write_text("\n".join(lines) + "\n")
    return path


def box_arrays(x: float, y: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and outward faces of a box standing on z = 0."""
    import trimesh

    m = trimesh.creation.box(extents=(x, y, z))
    v = np.asarray(m.vertices) + np.array([0.0, 0.0, z / 2.0])
    return v, np.asarray(m.faces)
