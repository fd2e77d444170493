"""``mobigrasp objects validate [NAME ...]``: physics validation of the library's grasps.

Every stored grasp of each object (all objects when no NAME is given) is executed by a floating
RG6 in MuJoCo: approach, close, lift, shake, ``--trials`` times under small pose and friction
perturbations. The success rate is stored back into the object's grasp file as ``sim_success``.
Objects run in parallel (``--backend local|ray|serial``) with a progress bar on stderr.

A grasp that could not be tested (the object does not rest on the validation pedestal, is too
heavy to try, the grasp's width is outside the stroke, every trial went unstable) is stored as
untested (NaN, as if never validated), never as a failure, and its object is reported as an
error (``UntestedGraspsError``, exit status 1) after the other objects have run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any

from mobigrasp.cli.args import positive_int
from mobigrasp.cli.args import seed as seed_arg
from mobigrasp.errors import LibraryError, MobigraspError, UntestedGraspsError

__all__ = ["add_parser", "validate_job"]


def add_parser(objects_subparsers: Any) -> argparse.ArgumentParser:
    """Add ``validate`` to the ``objects`` group's subparsers; returns the new parser."""
    p = objects_subparsers.add_parser(
        "validate", help="validate stored grasps in physics and store their success rates"
    )
    p.add_argument("names", nargs="*", metavar="NAME", help="objects (default: all)")
    p.add_argument(
        "--library",
        metavar="DIR",
        default=None,
        help="object library folder (default: $MOBIGRASP_LIBRARY or ./objects)",
    )
    p.add_argument("--gripper", default="rg6", choices=("rg6",), help="gripper to simulate")
    p.add_argument("--trials", type=int, default=None, help="trials per grasp (default 5)")
    p.add_argument("--seed", type=seed_arg, default=0, help="perturbation seed")
    p.add_argument("--force", type=float, default=None, help="grip force [N] (default 120)")
    p.add_argument(
        "--shake",
        type=float,
        default=None,
        help="total shake duration [s] (default 3; 0 turns the shake off)",
    )
    p.add_argument(
        "--max-grasps",
        type=positive_int,
        default=None,
        help="validate only the best N stored grasps of each object",
    )
    p.add_argument(
        "--backend",
        default="local",
        choices=("local", "ray", "serial"),
        help="run over objects in a local process pool, on Ray, or serially",
    )
    p.add_argument("--workers", type=int, default=None, help="local processes (default: CPUs)")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")
    p.set_defaults(func=_run)
    return p


def _config(args: argparse.Namespace) -> Any:
    from mobigrasp.config import from_mapping
    from mobigrasp.sim.validation import ValidationConfig

    overrides: dict[str, Any] = {"gripper": args.gripper}
    for key, value in (
        ("trials", args.trials),
        ("grip_force", args.force),
        ("shake_duration", args.shake),
    ):
        if value is not None:
            overrides[key] = value
    return from_mapping(ValidationConfig, None, **overrides)


def validate_job(
    root: str, name: str, config: Any, seed: int, max_grasps: int | None, progress: bool = False
) -> dict[str, Any]:
    """Validate the stored grasps of library object ``name`` and store ``sim_success``
    (``progress``: a bar over its grasps on stderr).

    Returns the result's summary plus ``stored``; a MobigraspError is returned as
    ``{"name": ..., "error": ...}`` so one bad object does not hide the others. Grasps that
    could not be tested are stored as NaN and the summary gets the ``error`` of
    :class:`~mobigrasp.errors.UntestedGraspsError` too.
    """
    import numpy as np

    from mobigrasp.objects.library import ObjectLibrary
    from mobigrasp.sim.validation import validate_grasps

    try:
        lib = ObjectLibrary(root)
        model = lib.load(name)
        grasps, meta = lib.load_grasps_with_meta(name, config.gripper)
        if len(grasps) == 0:
            raise LibraryError(f"object {name!r} has no stored {config.gripper} grasps")
        index = np.arange(len(grasps))
        if max_grasps is not None and max_grasps < len(grasps):
            index = np.argsort(-grasps.quality, kind="stable")[:max_grasps]
        result = validate_grasps(model, grasps.subset(index), config, seed=seed, progress=progress)
        sim = np.array(grasps.sim_success, dtype=float)
        sim[index] = result.sim_success
        provenance = {k: v for k, v in meta.items() if k not in ("mobigrasp", "object", "count")}
        provenance["validation"] = {
            "config": dataclasses.asdict(config),
            "seed": seed,
            "validated": len(index),
            "untested": int(len(index) - result.tested.sum()),
            "object_reason": result.object_reason or "",
        }
        lib.save_grasps(name, grasps.with_sim_success(sim), provenance)
        out = {"name": name, **result.summary(), "stored": True}
        try:
            result.check_tested()
        except UntestedGraspsError as e:  # stored as untested; the object still fails
            out["error"] = f"{type(e).__name__}: {e}"
        return out
    except MobigraspError as e:
        return {"name": name, "error": f"{type(e).__name__}: {e}"}


def _run(args: argparse.Namespace) -> int:
    from mobigrasp.objects.library import ObjectLibrary
    from mobigrasp.parallel import run_jobs

    lib = ObjectLibrary(args.library)
    names = args.names or lib.names()
    if not names:
        raise LibraryError(f"the library at {lib.root} holds no objects; add some first")
    for n in names:
        lib.path(n)  # unknown names fail before any work starts
    if args.max_grasps is not None and args.max_grasps < 1:
        raise LibraryError(f"--max-grasps must be at least 1, got {args.max_grasps}")
    config = _config(args)
    # one object runs in this process: show a bar over its grasps instead of over objects
    single = len(names) == 1
    jobs = [(str(lib.root), n, config, args.seed, args.max_grasps, single) for n in names]
    results = run_jobs(
        validate_job, jobs, backend=args.backend, workers=args.workers, desc="validate"
    )
    failed = [r for r in results if "error" in r]
    if args.json:
        print(json.dumps({"library": str(lib.root), "results": results}, indent=2))
    else:
        for r in results:
            if "stored" in r:  # an error names the object's reason itself
                print(_line(r, with_reason="error" not in r))
            if "error" in r:
                print(f"{r['name']}: error: {r['error']}")
    return 1 if failed else 0


def _line(r: dict[str, Any], with_reason: bool = True) -> str:
    """One object's text summary (``with_reason``: and why it could not be validated)."""
    mean = r["mean_success"]
    line = (
        f"{r['name']}: {r['grasps']} grasps, {r['tested']} tested, {r['trials']} trials, mean "
        f"success {'n/a' if mean is None else f'{mean:.2f}'}, held at least once "
        f"{r['held_any']}/{r['tested']} ({r['wall_time']:.1f} s)"
    )
    if with_reason and r["object_reason"]:
        line += f" -- {r['object_reason']}"
    return line
