"""``experiment objects``: the thesis' protocol on any library objects, in their resting poses."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mobigrasp.cli.main import main
from mobigrasp.errors import ConfigError
from mobigrasp.experiments import ExperimentConfig, trial_scene
from mobigrasp.experiments.objects import object_trial_specs
from mobigrasp.objects import cuboid


def test_an_objects_seeds_do_not_depend_on_its_neighbours() -> None:
    both = object_trial_specs(["flat", "can"], 3, 5, ("default", "thesis"))
    alone = object_trial_specs(["can"], 3, 5, ("default", "thesis"))
    assert [s.seed for s in both if s.row == "can"] == [s.seed for s in alone]
    assert {s.resting for s in both} == {"stable"}
    seeds = [s.seed for s in both if s.preset == "default"]
    assert len(set(seeds)) == 6  # one per (object, trial), shared by the presets
    with pytest.raises(ConfigError, match="more than once"):
        object_trial_specs(["can", "can"], 1, 0)
    with pytest.raises(ConfigError, match="at least one"):
        object_trial_specs([], 1, 0)


def test_a_stable_placement_rests_the_object_on_one_of_its_faces() -> None:
    model = cuboid(0.18, 0.10, 0.03, name="flat", mass=0.15)
    rest = model.rest_poses()
    normals = []
    for spec in object_trial_specs(["flat"], 12, 0):
        _, _, T = trial_scene(spec, model, ExperimentConfig())
        v = model.vertices @ T[:3, :3].T + T[:3, 3]
        assert v[:, 2].min() == pytest.approx(0.751, abs=1e-6)  # on the table top, 1 mm up
        # the object's up axis is one of its resting poses' up axes
        ups = rest.T[:, 2, :3]
        assert np.max(ups @ T[2, :3]) > 1.0 - 1e-9
        normals.append(tuple(np.round(T[2, :3], 6)))
    # most trials lie flat (the likely poses), not every one the same way up
    flat = [n for n in normals if abs(n[2]) > 0.99]
    assert len(flat) >= 6 and len(set(normals)) >= 2


def test_missing_objects_are_refused_before_any_trial(tmp_path, capsys) -> None:
    rc = main(
        [
            "experiment",
            "objects",
            "--objects",
            "teapot",
            "--library",
            str(tmp_path),
            "--out",
            str(tmp_path / "out"),
            "--json",
        ]
    )
    assert rc == 1
    err = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert "teapot" in err["message"] and "add-mesh" in err["message"]
    assert not (tmp_path / "out" / "objects.json").exists()


@pytest.mark.slow
def test_a_flat_box_is_grasped_lying_flat(tmp_path, capsys) -> None:
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline.library import build_object

    lib = ObjectLibrary(tmp_path / "lib")
    build_object(lib, cuboid(0.16, 0.09, 0.03, name="flat_box", mass=0.12))
    out = tmp_path / "out"
    rc = main(
        [
            "experiment",
            "objects",
            "--objects",
            "flat_box",
            "--trials",
            "1",
            "--seed",
            "2",
            "--library",
            str(lib.root),
            "--out",
            str(out),
            "--backend",
            "serial",
            "--mode",
            "672x376",
            "--json",
        ]
    )
    assert rc == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    data = json.loads((out / "objects.json").read_text())
    assert printed["summary"] == data["summary"]
    s = data["summary"]["ours"]
    row = s["rows"]["flat_box"]
    assert row["trials"] == 1 and s["success_rate"] == 1.0, data["trials"][0]["reason"]
    assert row["planning_s_median"] is not None and row["planning_s_max"] >= 0.0
    t = data["trials"][0]
    assert t["resting"] == "stable" and abs(np.array(t["placement_T_world_object"])[2, 2]) > 0.99
    assert data["meta"]["objects"] == ["flat_box"] and data["meta"]["seed"] == 2
