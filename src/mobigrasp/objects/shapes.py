"""Procedural everyday objects: families with dimensions drawn from a seed.

A user's objects are not the thesis' boxes and bottles. To measure what the pipeline does with
objects it was never tuned on, each family here makes a closed, outward-oriented mesh whose
dimensions (and mass) come from ``np.random.default_rng(seed)``: seed 0 of every family is the
set the project is developed against, any other seed a held-out set of the same kinds. The
meshes reach the library through the same path as a user's file (:func:`model_from_mesh`, kind
``mesh``, no declared symmetry), so nothing here gives the pipeline a hint a scan would not.

The families (sizes in metres; the ranges are those of the objects they stand for):

- ``flat_box``: a box lying flat, 12-20 x 7-11 x 2.5-3.5 cm (a tea or medicine box on its side).
- ``thin_tool``: a handle and a wider flat head, 2 cm tall at most (a spatula, a scraper).
- ``puck``: a low cylinder, radius 3.5-5 cm, 2.5-4 cm tall (a tin of shoe polish, a jar lid).
- ``can``: a cylinder, radius 3.2-4 cm, 9-13 cm tall, 0.3-0.45 kg.
- ``curved``: a tube bent along an arc, lying on its side (a banana, a bent pipe).
- ``foam_brick``: a light block, 7-9 x 5 x 5 cm, 20-40 g.
- ``drill``: a drill-sized tool: a body on a pistol grip and a battery foot, 0.9-1.3 kg.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mobigrasp.errors import InvalidMeshError, UnknownObjectError
from mobigrasp.objects.model import ObjectModel

__all__ = ["SHAPE_FAMILIES", "shape_mesh", "shape_object"]

GENERATOR_VERSION = "mobigrasp.objects.shapes/1"


def _box(x: float, y: float, z: float, at: tuple[float, float, float] = (0, 0, 0)) -> Any:
    import trimesh

    return trimesh.creation.box((x, y, z), trimesh.transformations.translation_matrix(at))


def _union(parts: list[Any]) -> Any:
    import trimesh

    mesh = trimesh.boolean.union(parts, engine="manifold")
    mesh.merge_vertices()
    return mesh


def _on_floor(mesh: Any) -> Any:
    """The mesh with its footprint centred on the origin and its lowest point on z = 0."""
    lo, hi = mesh.bounds
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return mesh


def _flat_box(rng: np.random.Generator) -> tuple[Any, float]:
    x, y, z = rng.uniform(0.12, 0.20), rng.uniform(0.07, 0.11), rng.uniform(0.025, 0.035)
    return _box(x, y, z), 250.0 * x * y * z  # a card box with contents: about 250 kg/m^3


def _thin_tool(rng: np.random.Generator) -> tuple[Any, float]:
    length, width = rng.uniform(0.10, 0.14), rng.uniform(0.022, 0.03)
    height = rng.uniform(0.016, 0.02)
    head_l, head_w = rng.uniform(0.06, 0.09), rng.uniform(0.05, 0.07)
    head_h = rng.uniform(0.010, 0.014)
    handle = _box(length, width, height, (-length / 2, 0.0, height / 2))
    head = _box(head_l + 0.01, head_w, head_h, (head_l / 2 - 0.005, 0.0, head_h / 2))
    mesh = _union([handle, head])
    return mesh, 700.0 * float(mesh.volume)  # wood and plastic


def _puck(rng: np.random.Generator) -> tuple[Any, float]:
    import trimesh

    r, h = rng.uniform(0.035, 0.05), rng.uniform(0.025, 0.04)
    mesh = trimesh.creation.cylinder(radius=r, height=h, sections=64)
    return mesh, 600.0 * float(mesh.volume)


def _can(rng: np.random.Generator) -> tuple[Any, float]:
    import trimesh

    r, h = rng.uniform(0.032, 0.04), rng.uniform(0.09, 0.13)
    return trimesh.creation.cylinder(radius=r, height=h, sections=64), rng.uniform(0.30, 0.45)


def _curved(rng: np.random.Generator) -> tuple[Any, float]:
    """A tube of radius r swept along an arc of radius R over ``sweep`` (a banana)."""
    import trimesh

    r, R = rng.uniform(0.016, 0.022), rng.uniform(0.10, 0.14)
    sweep = np.radians(rng.uniform(70.0, 100.0))
    n_arc, n_ring = 24, 20
    t = np.linspace(-sweep / 2, sweep / 2, n_arc)
    a = np.linspace(0, 2 * np.pi, n_ring, endpoint=False)
    # the arc in the x-y plane (it lies on its side), the ring about the arc's tangent
    taper = 1.0 - 0.35 * np.abs(t / (sweep / 2)) ** 2  # thinner towards the ends
    rr = r * taper[:, None]
    x = (R + rr * np.cos(a)[None]) * np.sin(t)[:, None]
    y = (R + rr * np.cos(a)[None]) * np.cos(t)[:, None] - R
    z = rr * np.sin(a)[None] + r
    v = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_arc - 1), np.arange(n_ring), indexing="ij")
    p00, p01 = i * n_ring + j, i * n_ring + (j + 1) % n_ring
    p10, p11 = p00 + n_ring, p01 + n_ring
    faces = np.concatenate(
        [np.stack([p00, p10, p11], -1).reshape(-1, 3), np.stack([p00, p11, p01], -1).reshape(-1, 3)]
    )
    ends = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    ends[0] = v[:n_ring].mean(axis=0)
    ends[1] = v[-n_ring:].mean(axis=0)
    c0, c1 = len(v), len(v) + 1
    ring = np.arange(n_ring)
    last = (n_arc - 1) * n_ring
    cap0 = np.stack([np.full(n_ring, c0), (ring + 1) % n_ring, ring], -1)
    cap1 = np.stack([np.full(n_ring, c1), last + ring, last + (ring + 1) % n_ring], -1)
    mesh = trimesh.Trimesh(np.vstack([v, ends]), np.vstack([faces, cap0, cap1]), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh, 950.0 * float(mesh.volume)


def _foam_brick(rng: np.random.Generator) -> tuple[Any, float]:
    x = rng.uniform(0.07, 0.09)
    return _box(x, 0.05, 0.05), rng.uniform(0.02, 0.04)


def _drill(rng: np.random.Generator) -> tuple[Any, float]:
    import trimesh

    body_l, body_r = rng.uniform(0.17, 0.21), rng.uniform(0.030, 0.036)
    grip_h, grip_w = rng.uniform(0.10, 0.13), rng.uniform(0.04, 0.05)
    foot = _box(0.11, 0.075, 0.05, (0.0, 0.0, 0.025))
    grip = _box(grip_w, 0.035, grip_h + 0.02, (0.0, 0.0, 0.05 + grip_h / 2))
    body = trimesh.creation.cylinder(radius=body_r, height=body_l, sections=48)
    z_body = 0.05 + grip_h + body_r - 0.01
    body.apply_transform(
        trimesh.transformations.translation_matrix([body_l / 2 - 0.05, 0.0, z_body])
        @ trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    )
    return _union([foot, grip, body]), rng.uniform(0.9, 1.3)


#: name -> mesh maker of one family (rng -> (trimesh mesh, mass [kg])).
SHAPE_FAMILIES: dict[str, Callable[[np.random.Generator], tuple[Any, float]]] = {
    "flat_box": _flat_box,
    "thin_tool": _thin_tool,
    "puck": _puck,
    "can": _can,
    "curved": _curved,
    "foam_brick": _foam_brick,
    "drill": _drill,
}


def shape_mesh(family: str, seed: int = 0) -> tuple[Any, float]:
    """(closed trimesh mesh [m], resting on z = 0 and centred over the origin, mass [kg]) of
    ``family`` drawn with ``seed``."""
    try:
        make = SHAPE_FAMILIES[family]
    except KeyError:
        raise UnknownObjectError(
            f"no shape family {family!r}; known: {', '.join(SHAPE_FAMILIES)}"
        ) from None
    mesh, mass = make(np.random.default_rng([seed, sorted(SHAPE_FAMILIES).index(family)]))
    if not (mesh.is_watertight and mesh.volume > 0):
        raise InvalidMeshError(f"shape {family} (seed {seed}) is not a closed outward mesh")
    return _on_floor(mesh), float(mass)


def shape_object(
    family: str, seed: int = 0, *, name: str | None = None, spacing: float = 0.003
) -> ObjectModel:
    """The ObjectModel of ``family`` drawn with ``seed``, as a user's mesh would be added
    (kind ``mesh``, no declared symmetry); named ``<family>`` for seed 0, else
    ``<family>_s<seed>``, unless ``name`` is given."""
    from mobigrasp.objects.builder import model_from_mesh

    mesh, mass = shape_mesh(family, seed)
    return model_from_mesh(
        name or (family if seed == 0 else f"{family}_s{seed}"),
        mesh,
        kind="mesh",
        mass=mass,
        mass_source="generator",
        spacing=spacing,
        seed=seed,
        provenance={"generator": GENERATOR_VERSION, "family": family, "seed": seed},
    )
