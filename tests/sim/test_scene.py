"""Scene building: TOML config, placement, settling, convex decomposition."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from mobigrasp.errors import ConfigError
from mobigrasp.objects.builder import model_from_mesh
from mobigrasp.objects.primitives import cuboid
from mobigrasp.sim import (
    SceneConfig,
    SimWorld,
    convex_parts,
    load_scene_config,
    place_on_table,
    resolve_objects,
)


def test_scene_toml_loads_and_unknown_keys_are_refused(tmp_path) -> None:
    good = tmp_path / "scene.toml"
    good.write_text(
        'seed = 4\nobjects = ["box"]\n[table]\nheight = 0.8\n[camera]\nmode = "672x376"\n'
    )
    cfg = load_scene_config(good)
    assert cfg.seed == 4 and cfg.objects == ("box",) and cfg.table.height == 0.8
    assert cfg.camera.mode == "672x376"
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = 1\ncolour = 'red'\n")
    with pytest.raises(ConfigError, match="colour"):
        load_scene_config(bad)
    nested = tmp_path / "nested.toml"
    nested.write_text("[table]\nlegs = 3\n")
    with pytest.raises(ConfigError, match="legs"):
        load_scene_config(nested)


def test_random_placement_is_seeded_on_the_table_and_without_overlap() -> None:
    models = resolve_objects(["box", "bottle", "carton", "medicine_box"])
    kw = dict(table_center=(0.0, 0.0), table_size=(1.2, 0.8), table_height=0.75, gap=0.03)
    a = place_on_table(models, np.random.default_rng(5), **kw)
    b = place_on_table(models, np.random.default_rng(5), **kw)
    np.testing.assert_array_equal(np.array(a), np.array(b))
    footprints = []
    for m, T in zip(models, a):
        v = m.vertices @ T[:3, :3].T + T[:3, 3]
        assert v[:, 2].min() == pytest.approx(0.751, abs=1e-6)  # resting on the top
        assert np.all(np.abs(v[:, 0]) <= 0.6) and np.all(np.abs(v[:, 1]) <= 0.4)
        footprints.append(v[:, :2])
    for i in range(len(models)):
        for j in range(i + 1, len(models)):
            d = np.linalg.norm(footprints[i][:, None] - footprints[j][None], axis=-1)
            assert d.min() > 0.02


def test_interpenetrating_object_is_lifted_and_settled_with_a_warning() -> None:
    box = cuboid(0.08, 0.08, 0.08, name="sunk", mass=0.3)
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.0, 0.75 - 0.03]  # 3 cm into the table top
    cfg = SceneConfig(objects=(), robot=False)
    with pytest.warns(UserWarning, match="sunk.*interpenetrates 'table' by 30"):
        w = SimWorld(cfg, [box], placements={"sunk": T})
    with w:
        z = w.T_world_object("sunk").translation[2]
        assert z == pytest.approx(0.75, abs=2e-3)
        assert w.object_speed() < 0.01


def test_settled_scene_objects_rest_on_the_table() -> None:
    cfg = SceneConfig(objects=("box", "bottle"), robot=False, seed=2)
    with SimWorld(cfg) as w:
        for name in w.object_names:
            m = w.objects[name]
            v = w.T_world_object(name).transform_points(m.vertices)
            assert v[:, 2].min() == pytest.approx(0.75, abs=3e-3)
        assert w.object_speed() < 0.01


def test_convex_parts_hull_for_convex_coacd_for_concave(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("MOBIGRASP_CACHE", str(tmp_path))
    box = trimesh.creation.box((0.1, 0.05, 0.02))
    assert len(convex_parts(box.vertices, box.faces)) == 1
    ring = trimesh.creation.annulus(0.03, 0.05, 0.04)
    parts = convex_parts(ring.vertices, ring.faces)
    assert len(parts) >= 3
    cached = list((tmp_path / "coacd").glob("*.npz"))
    assert len(cached) == 1
    again = convex_parts(ring.vertices, ring.faces)
    assert len(again) == len(parts)
    for (v1, _), (v2, _) in zip(parts, again):
        np.testing.assert_array_equal(v1, v2)
    # parts cover the ring: their vertices lie within the ring's bounds (plus a little)
    allv = np.vstack([v for v, _ in parts])
    assert np.all(np.abs(allv[:, :2]) <= 0.05 + 2e-3)


def test_concave_object_sits_on_its_parts(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("MOBIGRASP_CACHE", str(tmp_path))
    ring = trimesh.creation.annulus(0.03, 0.05, 0.04)
    ring.apply_translation([0, 0, 0.02])
    model = model_from_mesh("ring", ring, kind="mesh", mass=0.2)
    cfg = SceneConfig(objects=(), robot=False, resting="upright")
    with SimWorld(cfg, [model]) as w:
        ngeoms = sum(
            1 for i in range(w.model.ngeom) if w.model.geom(i).name.startswith("ring/collision")
        )
        assert ngeoms >= 3
        v = w.T_world_object("ring").transform_points(model.vertices)
        assert v[:, 2].min() == pytest.approx(0.75, abs=3e-3)


def test_objects_resolve_from_a_library_then_the_primitives(tmp_path) -> None:
    from mobigrasp.errors import UnknownObjectError
    from mobigrasp.objects.library import ObjectLibrary

    lib = ObjectLibrary(tmp_path / "lib")
    lib.add(cuboid(0.05, 0.04, 0.03, name="brick", mass=0.1))
    models = resolve_objects(["brick", "bottle"], tmp_path / "lib")
    assert [m.name for m in models] == ["brick", "bottle"]
    np.testing.assert_allclose(models[0].extents, [0.05, 0.04, 0.03], atol=1e-9)
    with pytest.raises(UnknownObjectError, match="mug"):
        resolve_objects(["mug"], tmp_path / "lib")
