"""``mobigrasp objects grasps`` and the library build path refuse an object heavier than the
gripper holds (``m g > 2 mu F_max``) with its numbers; ``--force`` overrides and says so."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mobigrasp.cli.main import main
from mobigrasp.errors import GraspError
from mobigrasp.grasping import GraspSet
from mobigrasp.objects import ObjectLibrary, cuboid

NUMBERS = (
    "mass 20 kg",
    "weight 196.2 N",
    "2 mu F_max = 2 x 0.8 x 120 N = 192.0 N",
    "mu = 0.8",
    "F_max = 120 N",
)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def _stand_in(model: Any, gripper: Any, config: Any = None, *, seed: int = 0) -> GraspSet:
    T = np.tile(np.eye(4), (3, 1, 1))
    return GraspSet(T, [0.05] * 3, [0.9, 0.5, 0.1], None, gripper.name, "object")


@pytest.fixture()
def lib(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> Path:
    """A library with ``heavy`` (a 10 cm box of 20 kg) and ``light`` (0.2 kg); grasp
    generation replaced by a stand-in (the serial backend runs it in this process)."""
    import mobigrasp.grasping

    monkeypatch.setattr(mobigrasp.grasping, "generate_grasps", _stand_in)
    root = tmp_path / "lib"
    L = ("--library", str(root))
    for name, size, mass in (("heavy", "0.1", "20"), ("light", "0.05", "0.2")):
        argv = ("objects", "add-box", size, size, "0.1", "--name", name, "--mass", mass)
        assert _run(capsys, *argv, *L)[0] == 0
    return root


def test_heavy_object_is_refused_and_the_others_still_get_grasps(
    lib: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, out, err = _run(capsys, "objects", "grasps", "--backend", "serial", "--library", str(lib))
    assert rc == 1
    line = next(s for s in err.splitlines() if s.startswith("mobigrasp: error: heavy:"))
    assert "GraspError: object 'heavy' is too heavy for the rg6" in line
    assert all(n in line for n in NUMBERS), line
    assert "pass --force" in line and "Traceback" not in err
    assert "light" in out
    stored = ObjectLibrary(lib)
    assert stored.grippers("heavy") == {} and stored.grippers("light") == {"rg6": 3}


def test_heavy_object_is_refused_in_json(lib: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ("objects", "grasps", "heavy", "light", "--backend", "serial", "--json")
    rc, out, _ = _run(capsys, *argv, "--library", str(lib))
    assert rc == 1
    rows = {r["name"]: r for r in json.loads(out)}
    assert rows["heavy"]["error"].startswith("GraspError: object 'heavy' is too heavy")
    assert all(n in rows["heavy"]["error"] for n in NUMBERS)
    assert rows["heavy"]["grasps"] == {} and "forced" not in rows["heavy"]
    assert rows["light"]["grasps"] == {"rg6": 3} and "error" not in rows["light"]


def test_force_overrides_and_says_so(lib: Path, capsys: pytest.CaptureFixture[str]) -> None:
    L = ("--library", str(lib))
    rc, out, err = _run(capsys, "objects", "grasps", "heavy", "--backend", "serial", "--force", *L)
    assert rc == 0, err
    warning = next(s for s in out.splitlines() if s.startswith("heavy: warning:"))
    assert all(n in warning for n in NUMBERS) and "anyway (--force)" in warning
    assert ObjectLibrary(lib).grippers("heavy") == {"rg6": 3}
    argv = ("objects", "grasps", "heavy", "light", "--backend", "serial", "--force", "--json")
    rc, out, err = _run(capsys, *argv, *L)
    assert rc == 0, err
    rows = {r["name"]: r for r in json.loads(out)}
    assert rows["heavy"]["forced"] is True and "--force" in rows["heavy"]["warning"]
    assert all(n in rows["heavy"]["warning"] for n in NUMBERS)
    assert "forced" not in rows["light"] and "warning" not in rows["light"]


def test_library_build_path_refuses_heavy_objects(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import mobigrasp.pipeline.library as build

    monkeypatch.setattr(build, "generate_grasps", _stand_in)
    library = ObjectLibrary(tmp_path / "lib")
    heavy = cuboid(0.1, 0.1, 0.1, mass=20.0, name="heavy")
    with pytest.raises(GraspError, match=r"too heavy for the rg6: mass 20 kg, weight 196.2 N"):
        build.build_object(library, heavy)
    assert "heavy" not in library  # refused before anything is stored
    assert build.build_object(library, heavy, force=True) == 3
    assert build.build_object(library, cuboid(0.05, 0.05, 0.1, mass=0.2, name="light")) == 3
