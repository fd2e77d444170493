"""Mesh import and repair: file formats, scans from YCB, and the refusals of bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from objects_helpers import box_arrays, write_obj

from mobigrasp.errors import InvalidMeshError, UnitsError
from mobigrasp.objects import (
    find_sdf,
    import_mesh,
    load_mesh,
    orient_outward,
    repair_mesh,
    sdf_mass,
)

YCB = ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "006_mustard_bottle")
SDF_MASS = {
    "003_cracker_box": 0.411,
    "004_sugar_box": 0.514,
    "005_tomato_soup_can": 0.349,
    "006_mustard_bottle": 0.603,
}


@pytest.fixture(scope="module")
def ycb_models(shared_data: Path) -> dict[str, object]:
    return {
        n: import_mesh(shared_data / "ycb" / "meshes" / f"{n}_textured.gltf", spacing=0.004)
        for n in YCB
    }


@pytest.mark.parametrize("name", YCB)
def test_ycb_scans_import_with_sdf_mass_and_outward_normals(ycb_models: dict, name: str) -> None:
    m = ycb_models[name]
    assert m.name == name and m.kind == "mesh" and m.symmetry.kind == "none"
    assert m.physical.mass == SDF_MASS[name] and m.physical.mass_source == "sdf"
    rep = m.provenance["source"]["repair"]
    assert rep["boundary_edges"] >= 0 and isinstance(rep["watertight"], bool)
    assert rep["watertight"] == (rep["boundary_edges"] == 0)
    assert m.provenance["mass"]["volume_source"] == ("mesh" if rep["watertight"] else "convex_hull")
    # glTF is y-up; the object frame is z-up: every YCB object stands on z ~ 0
    assert abs(m.bounds[0, 2]) < 0.01
    hull_c = trimesh.convex.convex_hull(m.vertices).centroid
    outward = np.einsum("ij,ij->i", m.normals, m.points - hull_c) > 0
    assert outward.mean() > 0.95  # only concave rims and lids may face the centroid
    assert len(m.points) > 500


def test_ycb_cracker_box_keeps_its_size(ycb_models: dict) -> None:
    ext = np.sort(ycb_models["003_cracker_box"].extents)
    np.testing.assert_allclose(ext, [0.0718, 0.1640, 0.2134], atol=1e-3)  # YCB: 60x158x210 mm+
    assert ycb_models["003_cracker_box"].extents[2] == pytest.approx(0.2134, abs=1e-3)  # upright


@pytest.mark.parametrize("fmt", ["obj", "stl", "ply", "glb"])
def test_each_format_round_trips_a_box(tmp_path: Path, fmt: str) -> None:
    v, f = box_arrays(0.04, 0.05, 0.06)
    path = tmp_path / f"box.{fmt}"
    trimesh.Trimesh(v, f).export(str(path))
    m = import_mesh(path, density=1000.0)
    mesh = m.to_trimesh()
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(0.04 * 0.05 * 0.06, rel=1e-6)
    if fmt != "glb":
        np.testing.assert_allclose(m.bounds, [v.min(0), v.max(0)], atol=1e-6)
    assert m.physical.mass == pytest.approx(1000 * 0.04 * 0.05 * 0.06, rel=1e-6)


def test_gltf_scene_is_flattened_with_node_transforms_and_turned_z_up(tmp_path: Path) -> None:
    scene = trimesh.Scene()
    a = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.3, 0.0]  # glTF: y up
    scene.add_geometry(a, node_name="a", transform=np.eye(4))
    scene.add_geometry(a.copy(), node_name="b", transform=T)
    path = tmp_path / "two.glb"
    scene.export(str(path))
    mesh, record = load_mesh(path)
    assert record["geometries"] == 2
    np.testing.assert_allclose(mesh.bounds, [[-0.01, -0.01, -0.01], [0.11, 0.01, 0.31]], atol=1e-7)


def test_scale_converts_millimetres_and_the_refusal_names_it(tmp_path: Path) -> None:
    v, f = box_arrays(40.0, 50.0, 60.0)
    path = write_obj(tmp_path / "mm.obj", v, f)
    with pytest.raises(UnitsError, match=r"--scale 0\.001"):
        import_mesh(path)
    m = import_mesh(path, scale=0.001)
    np.testing.assert_allclose(m.extents, [0.04, 0.05, 0.06], rtol=1e-12)


def test_repair_merges_removes_and_reorients(tmp_path: Path) -> None:
    v, f = box_arrays(0.05, 0.05, 0.05)
    soup = v[f].reshape(-1, 3)  # every triangle with its own vertices
    faces = np.arange(len(soup)).reshape(-1, 3)[:, ::-1]  # all inward
    faces = np.vstack([faces, faces[:2], [[0, 0, 1]]])  # two duplicates, one degenerate
    clean, rep = repair_mesh(trimesh.Trimesh(soup, faces, process=False))
    assert rep["vertices_in"] == len(soup) and rep["vertices"] == 8
    assert rep["duplicate_faces_removed"] == 2 and rep["degenerate_faces_removed"] == 1
    assert clean.is_watertight and rep["boundary_edges"] == 0
    assert clean.volume == pytest.approx(0.05**3, rel=1e-9)


def test_ray_parity_flips_an_inside_out_open_scan() -> None:
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32)
    keep = np.ones(len(cyl.faces), bool)
    keep[np.argmax(cyl.triangles_center[:, 2])] = False  # a hole in the lid
    open_inverted = trimesh.Trimesh(cyl.vertices, cyl.faces[keep][:, ::-1], process=False)
    assert not open_inverted.is_watertight
    assert orient_outward(open_inverted) == 1
    d = np.einsum("ij,ij->i", open_inverted.face_normals, open_inverted.triangles_center)
    assert np.all(d > 0)


def test_sdf_lookup_and_explicit_mass(shared_data: Path, tmp_path: Path) -> None:
    mesh = shared_data / "ycb" / "meshes" / "004_sugar_box_textured.gltf"
    assert find_sdf(mesh) == shared_data / "ycb" / "004_sugar_box.sdf"
    assert sdf_mass(shared_data / "ycb" / "004_sugar_box.sdf") == 0.514
    m = import_mesh(mesh, mass=0.2, spacing=0.01)
    assert m.physical.mass == 0.2 and m.physical.mass_source == "given"
    (tmp_path / "nomass.sdf").write_text("<sdf><model/></sdf>")
    assert sdf_mass(tmp_path / "nomass.sdf") is None


def test_refusals(tmp_path: Path) -> None:
    text = tmp_path / "notes.obj"
    text.write_text("this is a shopping list\nmilk\nbread\n")
    with pytest.raises(InvalidMeshError, match=r"no triangle mesh|empty"):
        import_mesh(text)
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    with pytest.raises(InvalidMeshError):
        import_mesh(empty)
    v, f = box_arrays(0.05, 0.05, 0.05)
    v[3] = np.nan
    with pytest.raises(InvalidMeshError, match="NaN"):
        import_mesh(write_obj(tmp_path / "nan.obj", v, f))
    v, f = box_arrays(0.05, 0.05, 0.05)
    v[2] = np.inf
    with pytest.raises(InvalidMeshError, match="infinite"):
        import_mesh(write_obj(tmp_path / "inf.obj", v, f))
    flat = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0.0]])
    with pytest.raises(InvalidMeshError, match="zero volume"):
        import_mesh(write_obj(tmp_path / "flat.obj", flat, np.array([[0, 1, 2], [0, 2, 3]])))
    line = np.array([[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0.0]])
    with pytest.raises(InvalidMeshError, match="degenerate"):
        import_mesh(write_obj(tmp_path / "line.obj", line, np.array([[0, 1, 2]])))
    with pytest.raises(InvalidMeshError, match="does not exist"):
        import_mesh(tmp_path / "missing.obj")
    (tmp_path / "x.fbx").write_text("")
    with pytest.raises(InvalidMeshError, match="unsupported"):
        import_mesh(tmp_path / "x.fbx")
