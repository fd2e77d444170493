"""The objects the pipeline needs, from the object library, built on the fly when missing.

On a fresh checkout the library (``./objects`` or ``$MOBIGRASP_LIBRARY``) is empty; the demo
and the experiment then build the objects they need (model, surface cloud, grasps of the
gripper), as ``mobigrasp objects build-defaults`` would, saying so on stderr: the thesis'
primitives from their generators, the YCB objects from the shared meshes
(``$MOBIGRASP_SHARED/data/ycb`` or ``<repo>/../shared/data/ycb``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from mobigrasp.errors import GraspError, LibraryError
from mobigrasp.grasping import GraspConfig, generate_grasps, get_gripper
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.grasping.gripper import check_payload
from mobigrasp.objects import import_mesh, thesis_object
from mobigrasp.objects.library import ObjectLibrary
from mobigrasp.objects.model import ObjectModel
from mobigrasp.objects.primitives import THESIS_OBJECTS
from mobigrasp.objects.ycb import ycb_mesh

__all__ = ["build_object", "ensure_objects", "ensure_ycb", "load_objects"]


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def build_object(
    library: ObjectLibrary,
    model: ObjectModel,
    *,
    gripper: str = "rg6",
    seed: int = 0,
    force: bool = False,
) -> int:
    """Store ``model`` (unless stored) and generate its grasps for ``gripper``; their count.

    Raises:
        GraspError: ``model`` is heavier than ``gripper`` holds at its maximum grip force
            (:func:`~mobigrasp.grasping.gripper.check_payload`; nothing is stored), unless
            ``force``; or no grasp was found.
    """
    g = get_gripper(gripper)
    if not force:
        check_payload(model, g)
    if model.name not in library:
        library.add(model)
    config = GraspConfig()
    grasps = generate_grasps(library.load(model.name), g, config, seed=seed)
    if len(grasps) == 0:
        raise GraspError(f"no {gripper} grasp found for {model.name!r}")
    library.save_grasps(
        model.name,
        grasps,
        {
            "generator": "mobigrasp.grasping.generate_grasps",
            "config": config.__dict__,
            "seed": seed,
            "built_by": "mobigrasp.pipeline.library",
        },
    )
    return len(grasps)


def _ensure(
    library: ObjectLibrary,
    names: Sequence[str],
    make: Callable[[str], ObjectModel],
    gripper: str,
    seed: int,
    progress: Callable[[str], None] | None,
) -> list[str]:
    missing = [n for n in names if n not in library or gripper not in library.grippers(n)]
    for i, name in enumerate(missing):
        t0 = time.perf_counter()
        if progress is not None:
            progress(
                f"building object {name!r} ({i + 1}/{len(missing)}: model and {gripper} "
                f"grasps) into {library.root} ..."
            )
        model = library.load(name) if name in library else make(name)
        n = build_object(library, model, gripper=gripper, seed=seed)
        if progress is not None:
            progress(f"  built {name!r} ({n} grasps) in {time.perf_counter() - t0:.1f} s")
    return missing


def ensure_objects(
    library: ObjectLibrary,
    names: Sequence[str],
    *,
    gripper: str = "rg6",
    seed: int = 0,
    progress: Callable[[str], None] | None = _stderr,
) -> list[str]:
    """Build the thesis objects among ``names`` that the library lacks (or that lack grasps of
    ``gripper``); returns the names built. Names that are neither in the library nor thesis
    objects raise LibraryError listing both."""
    unknown = [n for n in names if n not in library and n not in THESIS_OBJECTS]
    if unknown:
        raise LibraryError(
            f"object(s) {', '.join(unknown)} are not in the library at {library.root} and are "
            f"not thesis objects that can be built ({', '.join(THESIS_OBJECTS)}); library "
            f"holds: {', '.join(library.names()) or 'nothing'}"
        )
    return _ensure(library, names, thesis_object, gripper, seed, progress)


def ensure_ycb(
    library: ObjectLibrary,
    names: Sequence[str],
    *,
    gripper: str = "rg6",
    seed: int = 0,
    ycb: str | Path | None = None,
    progress: Callable[[str], None] | None = _stderr,
) -> list[str]:
    """Import the YCB objects among ``names`` the library lacks, with their grasps."""
    return _ensure(
        library, names, lambda n: import_mesh(ycb_mesh(n, ycb), name=n), gripper, seed, progress
    )


def load_objects(
    library: ObjectLibrary, names: Sequence[str] | None = None, *, gripper: str = "rg6"
) -> tuple[dict[str, ObjectModel], dict[str, GraspSet]]:
    """Models and grasps (of ``gripper``) of ``names`` (default: the whole library), each
    object's grasps in its own frame (``grasps[name].frame == name``)."""
    names = list(names) if names is not None else library.names()
    models = {n: library.load(n) for n in names}
    grasps = {}
    for n in names:
        if gripper in library.grippers(n):
            grasps[n] = library.load_grasps(n, gripper).of_object(n)
    return models, grasps
