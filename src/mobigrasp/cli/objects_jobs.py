"""The parallel jobs behind ``mobigrasp objects grasps`` and ``build-defaults``.

Each job is a top-level function of plain arguments (picklable for the process pool and Ray)
that opens the library itself and returns a summary dict; a MobigraspError inside a job is
returned as ``{"error": ...}`` so one bad object does not hide the others' results.

An object heavier than the gripper holds at its maximum grip force (``mass g > 2 mu F_max``,
:func:`mobigrasp.grasping.gripper.check_payload`) gets no grasps unless forced; a forced one
gets its grasps and a ``warning`` that names the numbers.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from mobigrasp import grasping
from mobigrasp.errors import GraspError, MobigraspError
from mobigrasp.objects import ObjectLibrary, import_mesh, thesis_object
from mobigrasp.objects.builder import minimum_width
from mobigrasp.objects.ycb import YCB_OBJECTS, ycb_dir

__all__ = ["YCB_OBJECTS", "build_job", "check_fits", "grasp_job", "ycb_dir"]


def check_fits(model: Any, gripper: Any) -> None:
    """GraspError when ``model`` is wider than the gripper's stroke in every direction."""
    w = minimum_width(model.vertices)
    if w > gripper.max_width:
        raise GraspError(
            f"object {model.name!r} is at least {w:.3f} m wide in every direction, more than the "
            f"{gripper.name} opens ({gripper.max_width:.3f} m): no grasp can fit; use a smaller "
            "object or a gripper with a longer stroke"
        )


def grasp_job(
    root: str,
    name: str,
    gripper_name: str,
    num: int | None,
    seed: int,
    config: dict[str, Any] | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """Generate grasps of ``gripper_name`` for library object ``name`` and store them.

    ``config`` is a GraspConfig mapping (a TOML table); ``num`` overrides its ``num_selected``.
    An object too heavy for the gripper is refused (``error``) unless ``force``, which
    generates its grasps and returns ``forced: True`` and the refusal as ``warning``.
    """
    from mobigrasp.grasping.gripper import check_payload, get_gripper

    warning = None
    try:
        lib = ObjectLibrary(root)
        model = lib.load(name)
        gripper = get_gripper(gripper_name)
        check_fits(model, gripper)
        try:
            check_payload(model, gripper)
        except GraspError as e:
            if not force:
                raise GraspError(f"{e}; pass --force to generate its grasps anyway") from None
            warning = f"{e}; generated its grasps anyway (--force)"
        from mobigrasp.config import from_mapping

        overrides = {} if num is None else {"num_selected": num}
        generate_grasps = grasping.generate_grasps  # looked up per call: swappable in tests
        cfg_obj = from_mapping(grasping.GraspConfig, dict(config or {}), **overrides)
        grasps = generate_grasps(model, gripper, cfg_obj, seed=seed)
        if num is not None and len(grasps) > num:
            grasps = grasps.sorted().subset(np.arange(num))
        if len(grasps) == 0:
            raise GraspError(f"no {gripper_name} grasp found for object {name!r}")
        cfg = dataclasses.asdict(cfg_obj)
        lib.save_grasps(
            name,
            grasps,
            {
                "generator": f"{generate_grasps.__module__}.{generate_grasps.__name__}",
                "config": cfg,
                "seed": seed,
                "requested": num,
            },
        )
        out: dict[str, Any] = {"name": name, "gripper": gripper_name, "grasps": len(grasps)}
        if warning is not None:
            out.update(forced=True, warning=warning)
        return out
    except MobigraspError as e:
        return {"name": name, "gripper": gripper_name, "error": f"{type(e).__name__}: {e}"}


def build_job(
    root: str,
    name: str,
    mesh: str | None,
    gripper_name: str,
    num: int | None,
    seed: int,
    overwrite: bool,
    with_grasps: bool,
    config: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Build one default object (a thesis primitive, or a YCB mesh when ``mesh`` is given) and,
    unless present already, its grasps."""
    lib = ObjectLibrary(root)
    out: dict[str, Any] = {"name": name}
    try:
        built = False
        if overwrite or name not in lib:
            model = thesis_object(name) if mesh is None else import_mesh(mesh, name=name)
            lib.add(model, overwrite=overwrite)
            built = True
        else:
            lib.load(name)  # a broken object is reported, not taken for built
        out["built"] = built
        if with_grasps and (built or gripper_name not in lib.grippers(name)):
            result = grasp_job(root, name, gripper_name, num, seed, config)
            if "error" in result:
                out["error"] = result["error"]
    except MobigraspError as e:
        out["error"] = f"{type(e).__name__}: {e}"
    return out
