"""``mobigrasp demo``: ``mobigrasp run`` on the simulated cell (``cells/sim.toml``) with the
thesis' objects set up on the table: the simulated DORA sees the table, localises itself,
perceives, chooses, moves (the base only if needed), grasps one of the objects and reports
every stage. ``--object unknown``: the scene also holds a procedural shape the library does
not have (a can, :data:`DEMO_UNKNOWN`), and the largest object identification does not know is
grasped from its partial cloud.

Writes to ``--out``: ``camera.png`` (the ZED2 view), ``overlay.png`` (masks, identities, posed
model points and the chosen grasp), ``approach.png`` (the hand at the grasp, open),
``held.png`` (the object lifted and held), ``scene_after.png``, ``plan.json`` and
``result.json``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mobigrasp.cli.args import seed

__all__ = ["register"]

DEMO_OBJECTS = ("bottle", "box", "carton", "medicine_box")
#: (shape family, seed) of the object not in the library that ``--object unknown`` grasps
DEMO_UNKNOWN = ("can", 3)


def register(subparsers: Any) -> None:
    from mobigrasp.cli.run import add_run_arguments

    p = subparsers.add_parser(
        "demo",
        help="the simulated DORA grasps an object, end to end",
        description=" ".join(__doc__.split("\n\n")[0].split()),
    )
    p.add_argument(
        "--object",
        default="bottle",
        help="object to grasp (default: bottle); unknown: a shape the library does not hold",
    )
    p.add_argument("--seed", type=seed, default=0, help="scene seed: object placement, noise")
    p.add_argument(
        "--cell",
        type=Path,
        default=None,
        metavar="FILE",
        help="a simulated cell file (default cells/sim.toml)",
    )
    p.add_argument(
        "--mode",
        default="1280x720",
        help="ZED2 camera mode: 2208x1242, 1920x1080, 1280x720 (default), 672x376",
    )
    add_run_arguments(p, out="demo_out")
    p.set_defaults(func=run)


def demo_setup(
    cell: Path | None, library: str | None, target: str, mode: str, progress: Any
) -> tuple[Any, Callable[[int], Any], Any, Any]:
    """The simulated cell file's config, a cell opener for a scene seed (the thesis' objects
    and ``target`` upright on the table), and the library's models and grasps."""
    from mobigrasp.cli.cell import open_cell_config
    from mobigrasp.errors import ConfigError
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline import ensure_objects, load_cell_config, load_objects
    from mobigrasp.pipeline.cell_file import sim_cell_file
    from mobigrasp.sim import SceneConfig
    from mobigrasp.sim.camera import CameraConfig

    config = load_cell_config(cell or sim_cell_file())
    if not config.robot.simulated or config.camera.kind != "sim":
        raise ConfigError(
            f"demo sets up a simulated scene: {config.source} is not a simulated cell "
            "(camera and robot kinds 'sim'); use `mobigrasp run --cell` for other cells"
        )
    lib = ObjectLibrary(library)
    scene_objects = list(DEMO_OBJECTS)
    if target not in scene_objects and target != "unknown":
        scene_objects.append(target)
    ensure_objects(lib, scene_objects, progress=progress)
    models, grasps = load_objects(lib)
    scene_models = [models[n] for n in scene_objects]
    if target == "unknown":  # in the scene, not among the candidates identification knows
        from mobigrasp.objects.shapes import shape_object

        shape = shape_object(*DEMO_UNKNOWN)
        scene_objects.append(shape.name)
        scene_models.append(shape)

    def open_cell(seed: int) -> Any:
        scene = SceneConfig(
            seed=seed,
            objects=tuple(scene_objects),
            resting="upright",
            camera=CameraConfig(mode=mode),
        )
        return open_cell_config(config, scene=scene, models=scene_models)

    return config, open_cell, models, grasps


def run(args: argparse.Namespace) -> int:
    from mobigrasp.cli.run import execute, say
    from mobigrasp.io import prepare_out_dir

    t_start = time.perf_counter()
    prepare_out_dir(args.out)  # a bad --out fails before any work
    _, open_cell, models, grasps = demo_setup(
        args.cell, args.library, args.object, args.mode, lambda m: say(args, m)
    )
    objects = list(DEMO_OBJECTS) + ([args.object] if args.object not in DEMO_OBJECTS else [])
    if args.object == "unknown":
        objects[-1] = "a {} (seed {}) not in the library".format(*DEMO_UNKNOWN)
    say(
        args,
        f"scene: seed {args.seed}, objects {', '.join(objects)} on the table; camera {args.mode}",
    )
    extra = {"seed": args.seed, "camera_mode": args.mode}
    return execute(args, lambda: open_cell(args.seed), args.object, models, grasps, extra, t_start)
