"""Grasps physics validation could not test are stored as untested (NaN), never as failures,
and ``mobigrasp objects validate`` exits 1 naming why."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mobigrasp.cli.main import main
from mobigrasp.errors import UntestedGraspsError
from mobigrasp.grasping import gripper as grippers
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.objects import ObjectLibrary, cuboid, cylinder
from mobigrasp.objects.shapes import shape_object
from mobigrasp.perception.grasps import grasp_matrix
from mobigrasp.sim import validation
from mobigrasp.sim.validation import ValidationConfig, validate_grasps

FAST = ValidationConfig(trials=1, shake_duration=0.0, close_time=0.3, lift_time=0.2, hold_time=0.1)
PEDESTAL = "does not rest on the validation pedestal"


def _side(z: float, y: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [0.0, y, z]
    return T


@pytest.fixture(scope="module")
def curved():
    """A banana lying on its side: it rolls off the validation pedestal."""
    return shape_object("curved")


@pytest.fixture()
def library(tmp_path: Path, curved) -> ObjectLibrary:
    lib = ObjectLibrary(tmp_path / "lib")
    lib.add(curved)
    T = np.stack([_side(0.02), _side(0.02, y=0.01), _side(0.02, y=-0.01)])
    lib.save_grasps("curved", GraspSet(T, [0.04] * 3, [0.9, 0.6, 0.3]), {"generator": "test"})
    lib.add(cylinder(0.03, 0.12, mass=0.3, name="can"))
    lib.save_grasps("can", GraspSet(_side(0.06)[None], [0.06], [0.8]), {"generator": "test"})
    return lib


def _validate(library: ObjectLibrary, *names: str, json_out: bool = False) -> list[str]:
    argv = ["objects", "validate", *names, "--library", str(library.root), "--trials", "1"]
    return [*argv, "--shake", "0", "--backend", "serial", *(["--json"] if json_out else [])]


def test_object_off_the_pedestal_is_untested_not_failed(curved) -> None:
    grasps = GraspSet(_side(0.02)[None], [0.04], [0.9])
    result = validate_grasps(curved, grasps, FAST)
    assert result.object_reason is not None and PEDESTAL in result.object_reason
    assert np.isnan(result.sim_success).all() and not result.tested.any()
    summary = result.summary()
    assert summary["tested"] == 0 and summary["untested"] == 1
    assert summary["mean_success"] is None and summary["held_any"] == 0
    assert result.to_dict()["sim_success"] == [None]  # JSON has no NaN
    with pytest.raises(UntestedGraspsError, match=f"'curved' was not validated: .*{PEDESTAL}"):
        result.check_tested()


def test_validate_cli_stores_nan_and_exits_1_in_json(library, capsys) -> None:
    assert main(_validate(library, "curved", "can", json_out=True)) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    results = {r["name"]: r for r in json.loads(captured.out)["results"]}
    bad = results["curved"]
    assert bad["error"].startswith("UntestedGraspsError: object 'curved' was not validated")
    assert PEDESTAL in bad["error"] and "untested (NaN" in bad["error"]
    assert bad["stored"] is True and bad["untested"] == 3 and bad["mean_success"] is None
    # the other object is still validated
    assert "error" not in results["can"] and results["can"]["tested"] == 1
    grasps, meta = library.load_grasps_with_meta("curved")
    assert np.isnan(grasps.sim_success).all()  # never 0.0
    assert meta["validation"]["untested"] == 3 and PEDESTAL in meta["validation"]["object_reason"]
    assert library.load_grasps("can").sim_success.tolist() == [1.0]


def test_validate_cli_names_the_cause_in_text(library, capsys) -> None:
    assert main(_validate(library, "curved")) == 1
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    assert "curved: 3 grasps, 0 tested" in out
    line = next(s for s in out.splitlines() if s.startswith("curved: error:"))
    assert "UntestedGraspsError" in line and PEDESTAL in line


def test_readers_take_untested_grasps_as_no_evidence(library, capsys) -> None:
    main(_validate(library, "curved"))
    capsys.readouterr()
    grasps = library.load_grasps("curved")
    # the camera-frame matrix scores them by quality, as grasps never validated
    np.testing.assert_allclose(grasp_matrix(grasps)[:, 13], grasps.quality)
    # best first by quality, as grasps never validated
    assert grasps.sorted().quality.tolist() == [0.9, 0.6, 0.3]


def test_too_heavy_to_try_and_too_wide_are_untested() -> None:
    lead = cylinder(0.03, 0.12, mass=30.0, name="lead")
    heavy = validate_grasps(lead, GraspSet(_side(0.06)[None], [0.06], [1.0]), FAST)
    assert heavy.object_reason.startswith("too heavy") and np.isnan(heavy.sim_success).all()
    assert "mass 30 kg, weight 294.3 N" in heavy.object_reason
    with pytest.raises(UntestedGraspsError, match="not validated: too heavy"):
        heavy.check_tested()
    box = cuboid(0.2, 0.05, 0.1, mass=0.2, name="wide")
    T = _side(0.05)
    result = validate_grasps(box, GraspSet(np.stack([T, T]), [0.2, 0.05], [0.5, 0.5]), FAST)
    assert np.isnan(result.sim_success[0]) and result.sim_success[1] == 1.0
    with pytest.raises(UntestedGraspsError, match=r"1 of 2 grasps .* wider than the stroke"):
        result.check_tested()


def test_unstable_trials_are_no_outcome(monkeypatch: pytest.MonkeyPatch) -> None:
    can = cylinder(0.03, 0.12, mass=0.3, name="can")
    unstable, held = (False, validation.UNSTABLE, None, None), (True, "held", 0.0, 0.06)
    outcomes = iter([unstable, unstable, unstable, held])
    monkeypatch.setattr(validation._Trial, "run", lambda self, T, w: next(outcomes))
    grasps = GraspSet(np.stack([_side(0.06), _side(0.06)]), [0.06, 0.06], [1.0, 1.0])
    cfg = dataclasses.replace(FAST, trials=2)
    # grasp 0: both trials unstable (untested); grasp 1: one unstable, one held (1/1)
    result = validate_grasps(can, grasps, cfg)
    assert np.isnan(result.sim_success[0]) and result.sim_success[1] == 1.0
    assert result.reasons[0] == "simulation unstable 2/2"
    with pytest.raises(UntestedGraspsError, match=r"1 of 2 grasps .* simulation unstable 2/2"):
        result.check_tested()


def test_validation_checks_weight_with_the_grasping_formula() -> None:
    lead = cylinder(0.03, 0.12, mass=30.0, name="lead")
    assert validation.friction_capacity(lead, 100.0) == grippers.friction_capacity(0.8, 100.0)
