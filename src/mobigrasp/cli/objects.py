"""``mobigrasp objects ...``: build and manage the object library (the offline half).

Every subcommand takes ``--library DIR`` (default ``$MOBIGRASP_LIBRARY`` or ``./objects``) and
``--json``. Long work (grasp generation, ``build-defaults``) shows progress bars on stderr and
runs in parallel over objects (``--backend local|ray|serial``).

``list`` reads every file of every object: broken objects are listed too, marked with what is
broken and how to repair it (``"broken": true`` and ``"error"`` in ``--json``), and make the
exit status 1, as a failed object does in ``grasps`` and ``build-defaults``: a script or CI job
that checks the library before a run sees it, while the sound objects are still listed.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

from mobigrasp.errors import LibraryError
from mobigrasp.objects import ObjectLibrary, cuboid, cylinder, import_mesh, milk_carton

__all__ = ["register"]


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--library",
        metavar="DIR",
        default=None,
        help="object library folder (default: $MOBIGRASP_LIBRARY or ./objects)",
    )
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")


def _model_args(p: argparse.ArgumentParser, name_required: bool = True) -> None:
    p.add_argument("--name", required=name_required, help="library name of the object")
    p.add_argument("--mass", type=float, default=None, help="mass [kg] (default: from density)")
    p.add_argument("--density", type=float, default=None, help="density [kg/m^3]")
    p.add_argument("--spacing", type=float, default=0.003, help="surface cloud spacing [m]")
    p.add_argument("--seed", type=int, default=0, help="sampling seed")
    p.add_argument("--overwrite", action="store_true", help="replace an existing object")


def _grasp_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--gripper", default="rg6", help="gripper model (rg6, gpd)")
    p.add_argument("--num", type=int, default=None, help="grasps to keep per object")
    p.add_argument("--seed", type=int, default=0, help="grasp generation seed")
    p.add_argument(
        "--backend",
        default="local",
        choices=("local", "ray", "serial"),
        help="run over objects in a local process pool, on Ray, or serially",
    )
    p.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="TOML",
        help="GraspConfig keys, at the top level or in a [grasping] table",
    )


def register(subparsers: Any) -> None:
    """Add the ``objects`` group and its subcommands to the top-level ``subparsers``."""
    group = subparsers.add_parser("objects", help="build and manage the object library")
    sub = group.add_subparsers(dest="objects_command", metavar="SUBCOMMAND")
    group.set_defaults(func=lambda args: (group.print_help(), 2)[1])

    p = sub.add_parser("add-box", help="add a cuboid X Y Z [m]")
    p.add_argument("x", type=float)
    p.add_argument("y", type=float)
    p.add_argument("z", type=float)
    _model_args(p)
    p.set_defaults(func=_add_box)

    p = sub.add_parser("add-cylinder", help="add a cylinder RADIUS HEIGHT [m]")
    p.add_argument("radius", type=float)
    p.add_argument("height", type=float)
    _model_args(p)
    p.set_defaults(func=_add_cylinder)

    p = sub.add_parser("add-carton", help="add the thesis' 1.5 l gable-top milk carton")
    _model_args(p, name_required=False)
    p.set_defaults(func=_add_carton, name="carton")

    p = sub.add_parser("add-mesh", help="add a mesh file (OBJ, STL, PLY, glTF/GLB)")
    p.add_argument("file", type=Path)
    p.add_argument(
        "--scale",
        type=float,
        default=1.0,
        help="coordinate factor to metres (0.001 for millimetres)",
    )
    p.add_argument("--sdf", type=Path, default=None, help="SDF file to take the mass from")
    _model_args(p)
    p.set_defaults(func=_add_mesh)

    p = sub.add_parser(
        "list",
        help="list the objects and their stored grasps; broken ones are marked (exit status 1)",
    )
    p.set_defaults(func=_list)

    p = sub.add_parser("show", help="describe an object; --png draws it with its best grasps")
    p.add_argument("name")
    p.add_argument("--png", type=Path, default=None, help="write a 3-D view to this PNG")
    p.add_argument("--gripper", default="rg6", help="gripper whose grasps to draw")
    p.set_defaults(func=_show)

    p = sub.add_parser("remove", help="delete an object")
    p.add_argument("name")
    p.set_defaults(func=_remove)

    p = sub.add_parser("grasps", help="generate and store grasps (all objects when no NAME)")
    p.add_argument("names", nargs="*", metavar="NAME")
    _grasp_args(p)
    p.add_argument(
        "--force",
        action="store_true",
        help="generate grasps even for an object heavier than the gripper holds "
        "(weight > 2 mu F_max), which is refused otherwise",
    )
    p.set_defaults(func=_grasps)

    p = sub.add_parser("export", help="write the thesis' point_cloud_/grasps_<name>.txt")
    p.add_argument("name")
    p.add_argument("--dir", type=Path, required=True, help="output folder")
    p.add_argument("--gripper", default="rg6", help="gripper whose grasps to export")
    p.set_defaults(func=_export)

    p = sub.add_parser("import", help="add an object from the thesis' text files")
    p.add_argument("name")
    p.add_argument("--dir", type=Path, required=True, help="folder holding the .txt files")
    p.add_argument("--gripper", default="rg6", help="gripper the grasp rows are for")
    p.add_argument("--mass", type=float, default=None, help="mass [kg]")
    p.add_argument(
        "--scale",
        type=float,
        default=1.0,
        help="coordinate factor to metres (0.001 for files in millimetres)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing object")
    p.set_defaults(func=_import)

    p = sub.add_parser(
        "build-defaults", help="build the thesis' 4 objects and the 4 YCB objects with grasps"
    )
    p.add_argument(
        "--ycb",
        type=Path,
        default=None,
        help="YCB folder with meshes/ and *.sdf (default: $MOBIGRASP_SHARED/data/ycb)",
    )
    p.add_argument("--overwrite", action="store_true", help="rebuild objects already there")
    p.add_argument("--no-grasps", action="store_true", help="build the models only")
    _grasp_args(p)
    p.set_defaults(func=_build_defaults)

    for action in sub.choices.values():
        _common(action)
    try:  # ``objects validate`` (physics validation) lives in its own module
        validate = importlib.import_module("mobigrasp.cli.validate")
        validate.add_parser(sub)
    except ModuleNotFoundError as e:
        if e.name != "mobigrasp.cli.validate":
            raise


# --- helpers ----------------------------------------------------------------------------------
def _library(args: argparse.Namespace) -> ObjectLibrary:
    return ObjectLibrary(args.library)


def _emit(args: argparse.Namespace, data: Any, text: str) -> None:
    print(json.dumps(data, indent=2, default=str) if args.json else text)


def _summary(lib: ObjectLibrary, name: str) -> dict[str, Any]:
    info = lib.info(name)
    return {
        "name": name,
        "kind": info["kind"],
        "extents": info["dimensions"]["extents"],
        "mass": info["physical"]["mass"],
        "mass_source": info["physical"]["mass_source"],
        "symmetry": info["symmetry"]["kind"],
        "surface_points": info["dimensions"]["surface_points"],
        "grasps": info["grasps"],
    }


def _row(lib: ObjectLibrary, name: str, error: str | None = None) -> dict[str, Any]:
    """The summary row of ``name``, or ``{"name", "broken": True, "error"}`` when it is broken."""
    if error is None:
        try:
            return {**_summary(lib, name), "broken": False}
        except LibraryError as e:
            error = str(e)
    return {"name": name, "broken": True, "error": error}


def _table(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return "(no objects)"
    head = f"{'name':<22} {'kind':<11} {'extents [mm]':<20} {'mass [kg]':>9}  grasps"
    lines = [head, "-" * len(head)]
    for r in rows:
        if r.get("broken"):
            lines.append(f"{r['name']:<22} BROKEN (see the error below)")
            continue
        ext = "x".join(f"{1000 * e:.0f}" for e in r["extents"])
        grasps = ", ".join(f"{g}: {n}" for g, n in r["grasps"].items()) or "-"
        lines.append(f"{r['name']:<22} {r['kind']:<11} {ext:<20} {r['mass']:>9.3f}  {grasps}")
    return "\n".join(lines)


def _added(args: argparse.Namespace, model: Any) -> int:
    lib = _library(args)
    lib.add(model, overwrite=args.overwrite)
    row = _summary(lib, model.name)
    _emit(args, row, f"added {model.name} to {lib.root}\n" + _table([row]))
    return 0


def _mass_kw(args: argparse.Namespace) -> dict[str, Any]:
    return {"mass": args.mass, "density": args.density, "spacing": args.spacing, "seed": args.seed}


# --- commands ---------------------------------------------------------------------------------
def _add_box(args: argparse.Namespace) -> int:
    return _added(args, cuboid(args.x, args.y, args.z, name=_name(args), **_mass_kw(args)))


def _add_cylinder(args: argparse.Namespace) -> int:
    model = cylinder(args.radius, args.height, name=_name(args), **_mass_kw(args))
    return _added(args, model)


def _add_carton(args: argparse.Namespace) -> int:
    return _added(args, milk_carton(name=_name(args), **_mass_kw(args)))


def _add_mesh(args: argparse.Namespace) -> int:
    model = import_mesh(
        args.file, name=_name(args), scale=args.scale, sdf=args.sdf, **_mass_kw(args)
    )
    return _added(args, model)


def _name(args: argparse.Namespace) -> str:
    from mobigrasp.objects import check_name

    name: str = check_name(args.name)
    lib = _library(args)
    if name in lib and not getattr(args, "overwrite", False):  # refuse before the slow work
        raise LibraryError(f"object {name!r} already exists in {lib.root}; pass --overwrite")
    lib.check_writable()
    return name


def _list(args: argparse.Namespace) -> int:
    lib = _library(args)
    rows = [_row(lib, n, error) for n, error in lib.scan().items()]
    _emit(args, rows, _table(rows))
    return _errors(r for r in rows if r["broken"])


def _errors(rows: Any) -> int:
    """Print ``mobigrasp: error: NAME: message`` for each row; 1 when there was any."""
    n = 0
    for r in rows:
        print(f"mobigrasp: error: {r['name']}: {r['error']}", file=sys.stderr)
        n += 1
    return 1 if n else 0


def _show(args: argparse.Namespace) -> int:
    lib = _library(args)
    lib.check(args.name)  # names the broken file, if any, before anything is shown
    info = lib.info(args.name)
    if args.png is not None:
        from mobigrasp.objects.plot import draw_object

        grasps = None
        if args.gripper in info["grasps"]:
            grasps = lib.load_grasps(args.name, args.gripper)
        draw_object(lib.load(args.name), grasps, args.png, _gripper(args.gripper))
        info["png"] = str(args.png)
    text = "\n".join(f"{k}: {v}" for k, v in info.items() if k != "provenance")
    _emit(args, info, text + f"\nprovenance: {json.dumps(info.get('provenance', {}))}")
    return 0


def _remove(args: argparse.Namespace) -> int:
    lib = _library(args)
    lib.remove(args.name)
    _emit(args, {"removed": args.name}, f"removed {args.name} from {lib.root}")
    return 0


def _export(args: argparse.Namespace) -> int:
    files = _library(args).export_thesis(args.name, args.dir, _gripper(args.gripper))
    _emit(args, [str(f) for f in files], "\n".join(f"wrote {f}" for f in files))
    return 0


def _import(args: argparse.Namespace) -> int:
    lib = _library(args)
    lib.import_thesis(
        args.name,
        args.dir,
        _gripper(args.gripper),
        mass=args.mass,
        scale=args.scale,
        overwrite=args.overwrite,
    )
    row = _summary(lib, args.name)
    _emit(args, row, f"imported {args.name} into {lib.root}\n" + _table([row]))
    return 0


def _gripper(name: str) -> Any:
    from mobigrasp.grasping.gripper import get_gripper

    return get_gripper(name)


def _grasps(args: argparse.Namespace) -> int:
    from mobigrasp.cli.objects_jobs import grasp_job
    from mobigrasp.parallel import run_jobs

    lib = _library(args)
    names = args.names or lib.names()
    if not names:
        raise LibraryError(f"the library at {lib.root} holds no objects; add some first")
    for n in names:
        lib.path(n)  # unknown names fail before any work starts
    _gripper(args.gripper)
    cfg = _grasp_config(args.config)
    jobs = [(str(lib.root), n, args.gripper, args.num, args.seed, cfg, args.force) for n in names]
    results = run_jobs(grasp_job, jobs, backend=args.backend, desc="grasps")
    return _report(args, lib, results, names)


def _build_defaults(args: argparse.Namespace) -> int:
    from mobigrasp.cli.objects_jobs import YCB_OBJECTS, build_job, ycb_dir
    from mobigrasp.objects import THESIS_OBJECTS
    from mobigrasp.parallel import run_jobs

    lib = _library(args)
    ycb = ycb_dir(args.ycb)
    _gripper(args.gripper)
    specs: list[tuple[str, str | None]] = [(n, None) for n in THESIS_OBJECTS]
    specs += [(n, str(ycb / "meshes" / f"{n}_textured.gltf")) for n in YCB_OBJECTS]
    root = str(lib.root)
    cfg = _grasp_config(args.config)
    jobs = [
        (root, n, mesh, args.gripper, args.num, args.seed, args.overwrite, not args.no_grasps, cfg)
        for n, mesh in specs
    ]
    results = run_jobs(build_job, jobs, backend=args.backend, desc="objects")
    return _report(args, lib, results, [n for n, _ in specs])


def _report(
    args: argparse.Namespace, lib: ObjectLibrary, results: list[dict[str, Any]], names: list[str]
) -> int:
    """Print the summary rows of ``names`` (with per-object errors and the warnings of forced
    objects); 1 when any failed."""
    by_name = {r["name"]: r for r in results}
    rows = []
    for n in names:
        row = _row(lib, n) if n in lib else {"name": n}
        row.pop("broken", None)
        row.update({k: v for k, v in by_name.get(n, {}).items() if k in _PASSED_ON})
        rows.append(row)
    text = _table([r for r in rows if "kind" in r])
    text += "".join(f"\n{r['name']}: warning: {r['warning']}" for r in rows if "warning" in r)
    _emit(args, rows, text)
    return _errors(r for r in rows if "error" in r)


#: the keys of a job's result that reach the printed rows
_PASSED_ON = ("error", "forced", "warning")


def _grasp_config(path: Path | None) -> dict[str, Any] | None:
    """The GraspConfig table of a TOML file, checked here so a bad key fails before any work."""
    if path is None:
        return None
    import tomllib

    from mobigrasp.config import from_mapping
    from mobigrasp.errors import ConfigError
    from mobigrasp.grasping import GraspConfig

    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ConfigError(f"cannot read grasp config {path}: {e}") from e
    table = data.get("grasping", data)
    from_mapping(GraspConfig, table)
    return dict(table)
