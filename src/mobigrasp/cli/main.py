"""Entry point of the ``mobigrasp`` command: one subcommand group per module.

Each command module exposes ``register(subparsers)`` which adds its parser and sets
``func(args) -> int`` on it. Modules are imported only when their group is used, so
``mobigrasp --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from collections.abc import Sequence

from mobigrasp import __version__
from mobigrasp.errors import MobigraspError

__all__ = ["main"]

# group name -> (module, one-line help)
GROUPS: dict[str, tuple[str, str]] = {
    "objects": ("mobigrasp.cli.objects", "build and manage the object library (offline half)"),
    "sim": ("mobigrasp.cli.sim", "the MuJoCo simulation of DORA"),
    "perceive": ("mobigrasp.cli.perceive", "detect, identify and localise objects and the robot"),
    "demo": ("mobigrasp.cli.demo", "the simulated DORA grasps an object, end to end"),
    "experiment": ("mobigrasp.cli.experiment", "the thesis' grasp experiments in simulation"),
}


def _build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mobigrasp", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"mobigrasp {__version__}")
    sub = parser.add_subparsers(dest="group", metavar="COMMAND")
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in GROUPS.items():
        if wanted is not None and wanted != name:
            sub.add_parser(name, help=help_text)
            continue
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:
                raise
            continue  # group not built yet
        mod.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = _build_parser(argv)
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args) or 0)
    except MobigraspError as e:
        if getattr(args, "json", False):
            print(json.dumps({"error": type(e).__name__, "message": str(e)}))
        print(f"mobigrasp: error: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into head & co.: not an error
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("mobigrasp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
