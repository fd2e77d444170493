"""Real-time factor of the simulated DORA scene with the arm moving.

Measures simulated seconds per wall-clock second (the real-time factor, RTF) for:

- ``full``: the default scene (table, three objects, DORA with its RG6), arm following a
  smooth joint trajectory within the UR10's speed limits, base driving slowly;
- baselines in the same run: ``no_objects`` (same, without objects) and ``arm_only`` (DORA
  alone: no objects, the table moved 28 m away so nothing touches).

Prints one JSON line per measurement and writes them to bench/results/sim_realtime.jsonl.
Usage: ``python bench/sim_realtime.py [--sim-seconds 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def _trajectory(q0: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, duration, int(duration * 50) + 1)
    amp = np.array([0.5, 0.3, 0.4, 0.5, 0.5, 0.8])
    phase = np.sin(2 * np.pi * t / duration)[:, None]
    return t, q0 + phase * amp  # peak speed 2 pi / duration * amp, within the limits


def measure(label: str, cfg, sim_seconds: float) -> dict:
    from mobigrasp.sim import SimWorld

    with SimWorld(cfg) as world:
        robot = world.robot
        t, q = _trajectory(robot.q, sim_seconds)
        robot.start_trajectory(t, q)
        robot.command_base(0.2, 0.1)
        steps = round(sim_seconds / world.dt)
        t0 = time.perf_counter()
        world.step(steps)
        wall = time.perf_counter() - t0
        return {
            "bench": "sim_realtime",
            "case": label,
            "sim_seconds": steps * world.dt,
            "wall_seconds": round(wall, 4),
            "rtf": round(steps * world.dt / wall, 2),
            "steps_per_second": round(steps / wall, 1),
            "nbody": int(world.model.nbody),
            "ngeom": int(world.model.ngeom),
            "timestep": world.dt,
        }


def main() -> None:
    from mobigrasp.sim import SceneConfig, TableConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-seconds", type=float, default=3.0)
    args = ap.parse_args()
    cases = {
        "arm_only": SceneConfig(objects=(), table=TableConfig(center=(20.0, 20.0))),
        "no_objects": SceneConfig(objects=()),
        "full": SceneConfig(),
    }
    results = [measure(k, c, args.sim_seconds) for k, c in cases.items()]
    base = {r["case"]: r["rtf"] for r in results}
    out = Path(__file__).resolve().parent / "results" / "sim_realtime.jsonl"
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a") as fh:
        for r in results:
            r["rtf_vs_arm_only"] = round(r["rtf"] / base["arm_only"], 3)
            r["rtf_vs_no_objects"] = round(r["rtf"] / base["no_objects"], 3)
            r["machine"] = platform.node()
            line = json.dumps(r)
            print(line)
            fh.write(line + "\n")


if __name__ == "__main__":
    main()
