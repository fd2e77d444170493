"""Object models: primitives, mesh import and repair, surface clouds, the library on disk."""

from mobigrasp.objects.builder import (
    DEFAULT_FRICTION,
    minimum_width,
    model_from_mesh,
    model_from_points,
    physical_properties,
)
from mobigrasp.objects.library import LIBRARY_ENV, ObjectLibrary, check_name, default_root
from mobigrasp.objects.mesh_io import find_sdf, import_mesh, load_mesh, sdf_mass
from mobigrasp.objects.model import ObjectModel, PhysicalProperties, Symmetry
from mobigrasp.objects.plot import draw_object
from mobigrasp.objects.primitives import (
    THESIS_OBJECTS,
    box_symmetry,
    carton_mesh,
    cuboid,
    cuboid_mesh,
    cylinder,
    cylinder_mesh,
    milk_carton,
    thesis_object,
    z_symmetry,
)
from mobigrasp.objects.repair import check_arrays, orient_outward, repair_mesh
from mobigrasp.objects.surface import poisson_disk, sample_surface
from mobigrasp.objects.thesis_io import (
    read_thesis_grasps,
    read_thesis_points,
    write_thesis_grasps,
    write_thesis_points,
)
from mobigrasp.objects.ycb import YCB_OBJECTS, ycb_dir, ycb_mesh

__all__ = [
    "DEFAULT_FRICTION",
    "LIBRARY_ENV",
    "THESIS_OBJECTS",
    "YCB_OBJECTS",
    "ObjectLibrary",
    "ObjectModel",
    "PhysicalProperties",
    "Symmetry",
    "box_symmetry",
    "carton_mesh",
    "check_arrays",
    "check_name",
    "cuboid",
    "cuboid_mesh",
    "cylinder",
    "cylinder_mesh",
    "default_root",
    "draw_object",
    "find_sdf",
    "import_mesh",
    "load_mesh",
    "milk_carton",
    "minimum_width",
    "model_from_mesh",
    "model_from_points",
    "orient_outward",
    "physical_properties",
    "poisson_disk",
    "read_thesis_grasps",
    "read_thesis_points",
    "repair_mesh",
    "sample_surface",
    "sdf_mass",
    "thesis_object",
    "write_thesis_grasps",
    "write_thesis_points",
    "ycb_dir",
    "ycb_mesh",
    "z_symmetry",
]
