"""Grasping an object the library does not hold: the pipeline's ``unknown`` target, and the
``experiment unknown`` command's refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mobigrasp.cli.main import main
from mobigrasp.errors import ConfigError
from mobigrasp.experiments.unknown import unknown_trials
from mobigrasp.pipeline import PipelineStop
from mobigrasp.pipeline.unknown import select_unknown


@pytest.mark.slow
def test_a_dry_run_on_an_unknown_object_plans_a_grasp_from_its_cloud() -> None:
    from mobigrasp.experiments import ExperimentConfig, TrialSpec, trial_scene
    from mobigrasp.objects.shapes import shape_object
    from mobigrasp.pipeline import pipeline_preset, run_grasp
    from mobigrasp.sim import SimCell, SimWorld

    # the first can of `experiment unknown --seed 0` (a held-out shape, in a stable pose);
    # not in any library: no model reaches the pipeline
    trial = unknown_trials(["can"], 1, 0)[0]
    model = shape_object("can", trial.shape_seed, name=trial.name)
    spec = TrialSpec(
        "can", trial.name, trial.name, None, 0, trial.seed, "default", resting="stable"
    )
    scene, sim_model, T = trial_scene(spec, model, ExperimentConfig(settle_time=0.2))
    with SimCell(SimWorld(scene, [sim_model], placements={model.name: T})) as cell:
        result = run_grasp(cell, "unknown", {}, {}, pipeline_preset("default"), dry_run=True)
        T_world_can = cell.observer.T_world_object(model.name).matrix
    assert result.status == "planned", result.reason
    assert [d[0] for d in result.detections] == ["unknown"]
    assert result.pose is None  # no pose: the grasps came from the cloud, in the camera frame
    stages = {s.name: s for s in result.stages}
    assert "pose" not in stages and stages["grasps from the cloud"].status == "ok"
    # the chosen grasp holds the can: its centre inside the can (object frame: the axis is z,
    # from 0 to the height)
    T_world_camera = result.frames.get("world", result.frames.camera).matrix
    centre = np.linalg.inv(T_world_can) @ T_world_camera @ np.asarray(result.chosen_grasp)[:, 3]
    radius, height = float(np.max(model.vertices[:, 0])), float(np.max(model.vertices[:, 2]))
    assert np.hypot(centre[0], centre[1]) < radius and 0.0 < centre[2] < height
    # the width is the can's extent along the closing direction (across it or end to end)
    u = (np.linalg.inv(T_world_can) @ T_world_camera @ np.asarray(result.chosen_grasp))[:3, 1]
    extent = 2 * radius * np.sqrt(max(0.0, 1.0 - u[2] ** 2)) + height * abs(u[2])
    assert abs(result.chosen_width - extent) < 0.015
    assert result.motion["arm"]["q_rad"]  # a trajectory was planned, nothing commanded


def test_no_unknown_detection_stops_before_anything_moves() -> None:
    with pytest.raises(PipelineStop, match="no detection was identified as unknown"):
        select_unknown([])


def test_a_familys_seeds_do_not_depend_on_its_neighbours() -> None:
    both = unknown_trials(["can", "puck"], 3, 2)
    alone = unknown_trials(["puck"], 3, 2)
    assert [t.seed for t in both if t.family == "puck"] == [t.seed for t in alone]
    assert all(t.shape_seed != 0 for t in both)  # held-out shapes, never the development set
    assert len({t.name for t in both}) == 6
    with pytest.raises(ConfigError, match="teapot"):
        unknown_trials(["teapot"], 1, 0)


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--families", "can,teapot"], "unknown shape family teapot; known: flat_box"),
        (["--families", "can,can"], "given more than once"),
        (["--variants", "partial,magic"], "unknown variant(s) ['magic']"),
        (["--library", "/nonexistent/library"], "does not exist"),
        (["--mode", "99x99"], "99x99"),
    ],
)
def test_experiment_unknown_refuses_bad_input_before_any_trial(
    tmp_path: Path, capsys, extra: list[str], words: str
) -> None:
    out = tmp_path / "o"
    rc = main(["experiment", "unknown", *extra, "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert rc == 1
    data = json.loads(captured.out)
    assert words in data["message"], data
    assert "Traceback" not in captured.err and not out.exists()


def test_experiment_unknown_refuses_bad_counts_at_parsing(capsys) -> None:
    for argv in (["--trials", "0"], ["--seed", "-1"], ["--backend", "gpu"]):
        with pytest.raises(SystemExit) as e:
            main(["experiment", "unknown", *argv])
        assert e.value.code == 2, argv
    assert "Traceback" not in capsys.readouterr().err
