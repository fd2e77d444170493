"""Primitive object generators: cuboid, cylinder, gable-top milk carton and the thesis' objects.

Every generator returns a watertight ``trimesh.Trimesh`` in the object frame: origin at the centre
of the bottom face, z up, so the object stands on its base at z = 0. :func:`make_primitive`
turns one into an :class:`~mobigrasp.objects.model.ObjectModel` with a surface cloud, mass from
a density and the primitive's rotational symmetry.

Densities are effective densities (mass of the real, filled object over its enclosed volume):

- ``bottle`` 0.0375 m x 0.22 m cylinder: a filled plastic water bottle, 900 kg/m^3 (water with
  a head space), about 0.87 kg;
- ``box`` 0.06 x 0.06 x 0.16 m: a filled food package, 400 kg/m^3, about 0.23 kg;
- ``carton``: the 1.5 l gable-top milk carton, filled, 1030 kg/m^3 for milk less 5 % head space,
  about 1.5 kg;
- ``medicine_box`` 0.10 x 0.045 x 0.03 m lying flat: a pharmacy box of blister packs (the common
  size of a 20-30 tablet box, 95-105 x 40-50 x 25-35 mm), 220 kg/m^3, about 0.03 kg.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import InvalidMeshError
from mobigrasp.objects.model import ObjectModel, Symmetry

__all__ = [
    "GENERATOR_VERSION",
    "THESIS_OBJECTS",
    "box_symmetry",
    "carton_mesh",
    "cuboid",
    "cuboid_mesh",
    "cylinder",
    "cylinder_mesh",
    "milk_carton",
    "thesis_object",
    "z_symmetry",
]

GENERATOR_VERSION = "primitives-1"

DEFAULT_DENSITY = {"cuboid": 500.0, "cylinder": 800.0, "carton": 1030.0 * 0.95}

# name -> (generator, parameters, effective density [kg/m^3])
THESIS_OBJECTS: dict[str, tuple[str, dict[str, Any], float]] = {
    "bottle": ("cylinder", {"radius": 0.0375, "height": 0.22}, 900.0),
    "box": ("cuboid", {"x": 0.06, "y": 0.06, "z": 0.16}, 400.0),
    "carton": ("carton", {}, 1030.0 * 0.95),
    "medicine_box": ("cuboid", {"x": 0.10, "y": 0.045, "z": 0.03}, 220.0),
}


def _positive(**values: float) -> None:
    for key, v in values.items():
        if not (np.isfinite(v) and v > 0):
            raise InvalidMeshError(f"{key} must be a positive length in metres, got {v!r}")
        if v > 2.0:
            from mobigrasp.errors import UnitsError

            raise UnitsError(f"{key} = {v} m is over 2 m; give lengths in metres (0.06, not 60)")


def cuboid_mesh(x: float, y: float, z: float) -> Any:
    """A box x * y * z [m] standing on its bottom face centred at the origin."""
    import trimesh

    _positive(x=x, y=y, z=z)
    return trimesh.creation.box(extents=(x, y, z), transform=_lift(z / 2.0))


def cylinder_mesh(radius: float, height: float, sections: int = 64) -> Any:
    """A cylinder about z, base centred at the origin; ``sections`` facets around."""
    import trimesh

    _positive(radius=radius, height=height)
    return trimesh.creation.cylinder(
        radius=radius, height=height, sections=sections, transform=_lift(height / 2.0)
    )


def carton_mesh(
    width: float = 0.072,
    depth: float = 0.097,
    height: float = 0.215,
    gable_height: float = 0.02,
    top_plate: float = 0.017,
    plate_thickness: float = 0.004,
    cap_diameter: float = 0.03,
    cap_height: float = 0.01,
    sections: int = 48,
) -> Any:
    """A gable-top milk carton (the thesis' 1.5 l carton by default), watertight.

    Parts, united with manifold3d: a body ``width`` (x) by ``depth`` (y) rising to
    ``height - gable_height - top_plate``, a gable roof whose ridge runs along x, a sealed top
    plate (fin) ``top_plate`` high and ``plate_thickness`` thick on the ridge, and a screw cap
    ``cap_diameter`` x ``cap_height`` standing normal to the middle of the +y roof slope.
    """
    import trimesh

    _positive(width=width, depth=depth, height=height, gable_height=gable_height)
    _positive(top_plate=top_plate, plate_thickness=plate_thickness)
    _positive(cap_diameter=cap_diameter, cap_height=cap_height)
    h_body = height - gable_height - top_plate
    if h_body <= 0:
        raise InvalidMeshError(
            f"carton height {height} m must exceed gable {gable_height} m + top plate {top_plate} m"
        )
    hx, hy = width / 2.0, depth / 2.0
    ridge = h_body + gable_height
    # body + roof: a convex pentagonal prism along x
    profile = [(-hy, 0.0), (hy, 0.0), (hy, h_body), (0.0, ridge), (-hy, h_body)]
    prism = np.array([(sx * hx, y, z) for sx in (-1.0, 1.0) for y, z in profile])
    shell = trimesh.convex.convex_hull(prism)
    plate = trimesh.creation.box(
        extents=(width, plate_thickness, top_plate + 0.002),
        transform=_lift(ridge + top_plate / 2.0 - 0.001),
    )
    # cap: axis normal to the +y slope, its base sunk 2 mm into the roof
    slope_normal = np.array([0.0, gable_height, hy])
    slope_normal /= np.linalg.norm(slope_normal)
    centre = np.array([0.0, hy / 2.0, h_body + gable_height / 2.0])
    sunk = 0.002
    cap_tf = np.eye(4)
    z_axis = slope_normal
    x_axis = np.array([1.0, 0.0, 0.0])
    cap_tf[:3, :3] = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    cap_tf[:3, 3] = centre + slope_normal * (cap_height - sunk) / 2.0
    cap = trimesh.creation.cylinder(
        radius=cap_diameter / 2.0, height=cap_height + sunk, sections=sections, transform=cap_tf
    )
    mesh = trimesh.boolean.union([shell, plate, cap], engine="manifold")
    # manifold3d computes in float32: snap its vertices back onto a 0.1 um grid in float64
    mesh = trimesh.Trimesh(np.round(np.asarray(mesh.vertices, dtype=np.float64), 7), mesh.faces)
    if not mesh.is_watertight:  # pragma: no cover - manifold3d always returns a closed mesh
        raise InvalidMeshError("carton union is not watertight")
    top = float(mesh.bounds[1, 2])
    if top > height + 1e-6:
        raise InvalidMeshError(
            f"carton cap reaches {top:.4f} m, above the total height {height} m; lower the cap"
        )
    return mesh


def _lift(dz: float) -> NDArray[np.float64]:
    T = np.eye(4)
    T[2, 3] = dz
    return T


# --- symmetry ---------------------------------------------------------------------------------
def box_symmetry(extents: Any, center: Any) -> Symmetry:
    """The proper rotations that map an axis-aligned box of ``extents`` onto itself.

    4 for three distinct sides, 8 with a square cross-section, 24 for a cube: the signed
    permutation matrices with determinant +1 that only swap equal sides.
    """
    ext = np.asarray(extents, dtype=float)
    rots = []
    for perm in itertools.permutations(range(3)):
        if not np.allclose(ext[list(perm)], ext, rtol=1e-9, atol=1e-12):
            continue
        for signs in itertools.product((1.0, -1.0), repeat=3):
            R = np.zeros((3, 3))
            R[np.arange(3), perm] = signs
            if np.linalg.det(R) > 0:
                rots.append(R)
    rots.sort(key=lambda R: -np.trace(R))  # identity first
    return Symmetry(
        kind="discrete",
        center=tuple(float(c) for c in center),  # type: ignore[arg-type]
        rotations=tuple(tuple(tuple(float(v) for v in row) for row in R) for R in rots),
    )


def z_symmetry(order: int, center: Any = (0.0, 0.0, 0.0)) -> Symmetry:
    """Discrete symmetry of ``order`` rotations about the z axis through ``center``."""
    rots = []
    for k in range(order):
        a = 2.0 * np.pi * k / order
        c, s = np.cos(a), np.sin(a)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        R[np.abs(R) < 1e-15] = 0.0
        rots.append(R)
    return Symmetry(
        kind="discrete",
        center=tuple(float(c) for c in center),  # type: ignore[arg-type]
        rotations=tuple(tuple(tuple(float(v) for v in row) for row in R) for R in rots),
    )


# --- models -----------------------------------------------------------------------------------
def cuboid(
    x: float,
    y: float,
    z: float,
    *,
    name: str = "cuboid",
    density: float | None = None,
    mass: float | None = None,
    spacing: float = 0.003,
    seed: int = 0,
) -> ObjectModel:
    """A box model x * y * z [m]; mass from ``mass`` [kg] or ``density`` [kg/m^3]."""
    mesh = cuboid_mesh(x, y, z)
    sym = box_symmetry((x, y, z), (0.0, 0.0, z / 2.0))
    params = {"x": x, "y": y, "z": z}
    return _model(name, mesh, "cuboid", sym, params, density, mass, spacing, seed)


def cylinder(
    radius: float,
    height: float,
    *,
    name: str = "cylinder",
    density: float | None = None,
    mass: float | None = None,
    spacing: float = 0.003,
    seed: int = 0,
    sections: int = 64,
) -> ObjectModel:
    """A cylinder model about z [m]; continuous symmetry about z."""
    mesh = cylinder_mesh(radius, height, sections)
    sym = Symmetry(kind="continuous", axis=(0.0, 0.0, 1.0), center=(0.0, 0.0, height / 2.0))
    params = {"radius": radius, "height": height, "sections": sections}
    return _model(name, mesh, "cylinder", sym, params, density, mass, spacing, seed)


def milk_carton(
    *,
    name: str = "carton",
    density: float | None = None,
    mass: float | None = None,
    spacing: float = 0.003,
    seed: int = 0,
    **dims: float,
) -> ObjectModel:
    """The gable-top milk carton model (see :func:`carton_mesh` for ``dims``).

    Symmetry: 180 deg about z. Body, roof and top plate have it exactly; the cap on one roof
    slope does not, and is ignored as the thesis ignores it (a 3 cm feature on a 21.5 cm box).
    """
    mesh = carton_mesh(**dims)  # type: ignore[arg-type]
    h = float(mesh.bounds[1, 2])
    sym = z_symmetry(2, (0.0, 0.0, h / 2.0))
    return _model(name, mesh, "carton", sym, dict(dims), density, mass, spacing, seed)


def thesis_object(name: str, *, spacing: float = 0.003, seed: int = 0) -> ObjectModel:
    """One of the thesis' objects: ``bottle``, ``box``, ``carton`` or ``medicine_box``."""
    try:
        gen, params, density = THESIS_OBJECTS[name]
    except KeyError:
        from mobigrasp.errors import UnknownObjectError

        raise UnknownObjectError(
            f"no thesis object {name!r}; known: {', '.join(THESIS_OBJECTS)}"
        ) from None
    if gen == "cylinder":
        return cylinder(name=name, density=density, spacing=spacing, seed=seed, **params)
    if gen == "cuboid":
        return cuboid(name=name, density=density, spacing=spacing, seed=seed, **params)
    return milk_carton(name=name, density=density, spacing=spacing, seed=seed, **params)


def _model(
    name: str,
    mesh: Any,
    kind: str,
    symmetry: Symmetry,
    params: dict[str, Any],
    density: float | None,
    mass: float | None,
    spacing: float,
    seed: int,
) -> ObjectModel:
    from mobigrasp.objects.builder import model_from_mesh

    return model_from_mesh(
        name,
        mesh,
        kind=kind,
        symmetry=symmetry,
        density=DEFAULT_DENSITY[kind] if density is None and mass is None else density,
        mass=mass,
        spacing=spacing,
        seed=seed,
        provenance={"generator": GENERATOR_VERSION, "parameters": params},
    )
