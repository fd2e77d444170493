"""Object models for the grasping tests, built here from trimesh primitives and the YCB scans.

Primitives have their origin at the centre of the bottom face, z up (as the objects package's).
"""

from __future__ import annotations

from pathlib import Path

import trimesh

from mobigrasp.objects.model import ObjectModel, PhysicalProperties

YCB = ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "006_mustard_bottle")


def model_from_mesh(mesh: trimesh.Trimesh, name: str, spacing: float = 0.003, seed: int = 0):
    """ObjectModel with an area-weighted surface sample of about one point per spacing^2."""
    count = int(max(500, mesh.area / spacing**2))
    points, face = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return ObjectModel(
        name,
        mesh.vertices,
        mesh.faces,
        points,
        mesh.face_normals[face],
        PhysicalProperties(0.2),
        kind="mesh",
    )


def box_model(extents, name: str = "box", **kw) -> ObjectModel:
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation([0.0, 0.0, extents[2] / 2.0])
    return model_from_mesh(mesh, name, **kw)


def cylinder_model(radius: float, height: float, name: str = "cylinder", **kw) -> ObjectModel:
    mesh = trimesh.creation.cylinder(radius=radius, height=height, sections=96)
    mesh.apply_translation([0.0, 0.0, height / 2.0])
    return model_from_mesh(mesh, name, **kw)


def ycb_model(shared_data: Path, name: str) -> ObjectModel:
    """A YCB scan with its face normals (the scans' faces are wound outward, not watertight)."""
    mesh = trimesh.load(shared_data / "ycb" / "meshes" / f"{name}_textured.gltf", force="mesh")
    return model_from_mesh(mesh, name)
