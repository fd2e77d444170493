"""Every name a subpackage exports in __all__ imports, and importing mobigrasp stays light."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys

import pytest

import mobigrasp

SUBPACKAGES = sorted(
    m.name for m in pkgutil.iter_modules(mobigrasp.__path__, "mobigrasp.") if m.ispkg
)


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_all_names_import(name: str) -> None:
    mod = importlib.import_module(name)
    exported = getattr(mod, "__all__", None)
    assert exported is not None, f"{name} has no __all__"
    for attr in exported:
        assert hasattr(mod, attr), f"{name}.__all__ names {attr!r} but it does not exist"


def test_core_import_is_light() -> None:
    code = (
        "import sys, mobigrasp, mobigrasp.geometry, mobigrasp.grasping; "
        "heavy = [m for m in ('mujoco', 'open3d', 'cv2', 'ray', 'torch') if m in sys.modules]; "
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"importing the core pulled in {out.stdout.strip()}"
