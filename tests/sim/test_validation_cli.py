"""``mobigrasp objects validate``: validates the library's grasps and stores sim_success."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mobigrasp.cli.main import main
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.objects import ObjectLibrary, cylinder


@pytest.fixture()
def library(tmp_path):
    lib = ObjectLibrary(tmp_path / "lib")
    lib.add(cylinder(0.03, 0.12, mass=0.3, name="can"))
    held, air = np.eye(4), np.eye(4)
    held[:3, 3] = [0.0, 0.0, 0.06]
    air[:3, 3] = [0.0, 0.25, 0.06]
    lib.save_grasps(
        "can", GraspSet(np.stack([held, air]), [0.06, 0.06], [0.9, 0.1]), {"generator": "test"}
    )
    lib.add(cylinder(0.03, 0.12, mass=0.3, name="bare"))  # no grasps stored
    return lib


def test_validate_stores_success_and_reports_json(library, capsys) -> None:
    argv = [
        "objects",
        "validate",
        "can",
        "--library",
        str(library.root),
        "--trials",
        "1",
        "--shake",
        "0.6",
        "--backend",
        "serial",
        "--json",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    (result,) = out["results"]
    assert result["name"] == "can" and result["stored"] is True
    assert result["reasons"]["held"] == 1
    grasps, meta = library.load_grasps_with_meta("can")
    assert grasps.sim_success.tolist() == [1.0, 0.0]
    assert meta["generator"] == "test"  # the generator's provenance is kept
    assert meta["validation"]["config"]["trials"] == 1


def test_object_without_grasps_is_reported_not_crashed(library, capsys) -> None:
    argv = [
        "objects",
        "validate",
        "--library",
        str(library.root),
        "--trials",
        "1",
        "--shake",
        "0",
        "--max-grasps",
        "1",
        "--backend",
        "serial",
    ]
    assert main(argv) == 1  # one object failed
    text = capsys.readouterr().out
    assert "bare: error:" in text and "no grasps" in text
    assert "can: 1 grasps" in text
    assert library.load_grasps("can").sim_success[0] == 1.0
    assert np.isnan(library.load_grasps("can").sim_success[1])  # not validated


def test_bad_values_are_refused(library, capsys) -> None:
    base = ["objects", "validate", "can", "--library", str(library.root)]
    assert main([*base, "--trials", "0"]) == 1
    assert "trials" in capsys.readouterr().err
    assert main(["objects", "validate", "nothere", "--library", str(library.root)]) == 1
    assert "nothere" in capsys.readouterr().err
