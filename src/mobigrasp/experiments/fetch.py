"""The fetch experiment: DORA drives to a table, re-localises from its tags and grasps.

Protocol (``mobigrasp experiment fetch``): a 1.6 x 0.8 m table; in every trial DORA starts with
its arm stowed (:data:`STOW_Q`), its base centre 1-3 m in front of the table's near long edge
(uniform, at a lateral position uniform along the table's length) at a uniform heading; one
target object stands upright anywhere on the table top (its footprint centre uniform over the
top less ``target_margin`` from each edge, the far side included) at a uniform heading. Two
variants run on the same seeds, so they see the same start, placement and sensor noise:

- ``ours``: the pipeline as it is (:func:`mobigrasp.pipeline.run_grasp`): whole-body planning
  places the base only as far as the grasp needs, drives, re-localises from the tags and
  re-plans after every base move;
- ``baseline``: perceive and localise once (a dry run of the same pipeline), drive to a fixed
  stand-off in front of the object (:func:`standoff_pose`: ``baseline_standoff`` from the
  table's edge nearest to the object, level with the object, facing the table), then run the
  same pipeline, which re-localises and grasps (and may still move the base if it must).

Every base move and arm motion goes through the cell's safety envelope (the guard's counts
are in each trial) and the simulation's monitors (arm joint and speed limits, robot-table
contacts; the base's MiR200 limits, :class:`mobigrasp.sim.meter.MotionMeter`). Time is the
simulated robot time of the whole trial; energy and base distance are measured in the
simulation (the meter's module doc defines them).

The camera: a ceiling-mounted ZED2 (2.8 m up, above the near side of the table) looking down
at the floor in front of the table, so the tags are in view in the whole start region and at
every base pose around the table, at 2208x1242 (docs/pipeline.md gives the coverage figures).
Module layout: this module holds the protocol (config, draws, the stand-off, the summary);
:mod:`mobigrasp.experiments.fetch_run` runs one trial on an open cell.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from mobigrasp.config import bounds, to_mapping, validate
from mobigrasp.errors import ConfigError

__all__ = [
    "FETCH_VARIANTS",
    "STOW_Q",
    "FetchConfig",
    "FetchTrial",
    "fetch_trials",
    "standoff_pose",
    "summarise_fetch",
]

FETCH_VARIANTS = ("ours", "baseline")
#: [rad] the arm's start: DORA's folded ``q_ready`` with the shoulder panned 0.8 rad to the
#: right, so the folded arm lies over the top plate's tag-free front-right corner; with
#: ``q_ready`` the upper arm hides the rear tags from a ceiling camera at some headings (4 of 20
#: starts of a first run could not be localised)
STOW_Q: tuple[float, ...] = (0.578 - 0.8, -1.235, -2.017, 1.681, -1.571, 0.578)


@dataclass(frozen=True)
class FetchConfig:
    """The fetch cell and protocol (see the module doc); lengths [m], world frame.

    The table is centred at the world origin, its length along x; the robot starts on its
    -y side. ``base_tolerance`` (position [m], heading [rad]) is how closely both variants'
    base goals must be reached: a MiR200-like 2 cm / 0.01 rad instead of the pipeline's 5 mm /
    0.005 rad, since the run re-localises and re-plans after every base move anyway (with
    5 mm the simulated go-to-pose controller can turn back and forth for a minute at a goal).
    """

    table_size: tuple[float, float] = field(default=(1.6, 0.8), metadata=bounds(0.4, 4.0))
    start_distance: tuple[float, float] = field(default=(1.0, 3.0), metadata=bounds(0.5, 6.0))
    target_margin: float = field(default=0.08, metadata=bounds(0.0, 0.3))
    objects: tuple[str, ...] = ("bottle", "carton")
    baseline_standoff: float = field(default=0.70, metadata=bounds(0.35, 2.0))
    camera_mode: str = "2208x1242"
    camera_position: tuple[float, float, float] = (0.8, -1.2, 2.8)
    camera_target: tuple[float, float, float] = (0.0, -0.8, 0.3)
    settle_time: float = field(default=1.0, metadata=bounds(0.0, 30.0))
    base_tolerance: tuple[float, float] = field(default=(0.02, 0.01), metadata=bounds(1e-3, 0.2))
    arm_q: tuple[float, ...] = STOW_Q

    def __post_init__(self) -> None:
        validate(self)
        if self.start_distance[0] > self.start_distance[1]:
            raise ConfigError(f"start_distance {self.start_distance}: give (min, max)")
        if not self.objects:
            raise ConfigError("objects: give at least one library object")
        if 2 * self.target_margin >= min(self.table_size):
            raise ConfigError(f"target_margin {self.target_margin} leaves no table top")

    def camera(self) -> Any:
        from mobigrasp.sim.camera import CameraConfig

        return CameraConfig(
            mode=self.camera_mode, position=self.camera_position, target=self.camera_target
        )


@dataclass(frozen=True)
class FetchTrial:
    """One trial of one variant: its seed, the target and the draws both variants share.

    Attributes:
        start: (x [m], y [m], yaw [rad]) of the base in the world.
        target_xy: (x, y) [m] of the target's footprint centre in the world; target_yaw [rad].
    """

    trial: int
    seed: int
    variant: Literal["ours", "baseline"]
    target: str
    start: tuple[float, float, float]
    target_xy: tuple[float, float]
    target_yaw: float


def fetch_trials(
    trials: int,
    seed: int,
    config: FetchConfig | None = None,
    variants: Sequence[str] = FETCH_VARIANTS,
) -> list[FetchTrial]:
    """Every (trial, variant); trial k has seed ``seed * 100000 + k``, shared by the variants.

    From ``np.random.default_rng(trial seed)``: the start distance, lateral position and
    heading, the target's position and heading, and which of ``config.objects`` it is.
    """
    cfg = config or FetchConfig()
    if trials < 1 or trials > 99_999:
        raise ConfigError(f"trials must be in [1, 99999], got {trials}")
    if seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed}")
    bad = [v for v in variants if v not in FETCH_VARIANTS]
    if bad or not variants:
        raise ConfigError(f"unknown variant(s) {bad}; choose from {', '.join(FETCH_VARIANTS)}")
    seeds = int(seed) * 100_000 + np.arange(trials)
    hx, hy = np.asarray(cfg.table_size) / 2.0
    m = cfg.target_margin
    out = []
    for k, s in enumerate(seeds):
        u = np.random.default_rng(int(s)).uniform(size=6)
        d = cfg.start_distance[0] + u[0] * (cfg.start_distance[1] - cfg.start_distance[0])
        start = (float(-hx + 2 * hx * u[1]), float(-hy - d), float(np.pi * (2 * u[2] - 1)))
        xy = (float(-hx + m + 2 * (hx - m) * u[3]), float(-hy + m + 2 * (hy - m) * u[4]))
        pick = np.random.default_rng([int(s), 1]).integers(len(cfg.objects))
        yaw = float(np.pi * (2 * np.random.default_rng([int(s), 2]).uniform() - 1))
        for v in variants:
            out.append(FetchTrial(k, int(s), v, cfg.objects[pick], start, xy, yaw))  # type: ignore[arg-type]
    return out


def standoff_pose(
    target_xy: ArrayLike,
    table_size: ArrayLike,
    standoff: float,
    table_center: ArrayLike = (0.0, 0.0),
) -> tuple[float, float, float]:
    """The baseline's base pose (x [m], y [m], yaw [rad]) for a target at ``target_xy``.

    The base centre lies ``standoff`` [m] out from the table edge nearest to the target,
    along that edge's outward normal, level with the target (its projection onto the edge),
    and the base faces the table (x along the inward normal). The table is axis-aligned.
    """
    p = np.asarray(target_xy, float) - np.asarray(table_center, float)
    half = np.asarray(table_size, float) / 2.0
    # distances to the +x, -x, +y, -y edges, and their outward normals
    gaps = np.array([half[0] - p[0], half[0] + p[0], half[1] - p[1], half[1] + p[1]])
    normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    i = int(np.argmin(gaps))
    n = normals[i]
    on_edge = np.where(n != 0, n * half, np.clip(p, -half, half))
    xy = on_edge + standoff * n + np.asarray(table_center, float)
    return float(xy[0]), float(xy[1]), float(np.arctan2(-n[1], -n[0]))


def summarise_fetch(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per variant: success rate, means of time, base distance and energy (over all trials,
    and over the successful ones), how trials ended, and safety totals."""
    out: dict[str, Any] = {}
    for v in FETCH_VARIANTS:
        recs = [r for r in records if r["variant"] == v]
        if not recs:
            continue
        ok = [r for r in recs if r["label"] != "failure"]

        def mean(key: str, rs: Sequence[dict[str, Any]] = recs) -> float | None:
            return float(np.mean([r["measured"][key] for r in rs])) if rs else None

        safety: dict[str, int] = {}
        for r in recs:
            for k, n in r["violations"].items():
                safety[k] = safety.get(k, 0) + int(n)
        status: dict[str, int] = {}
        for r in recs:
            status[r["status"]] = status.get(r["status"], 0) + 1
        out[v] = {
            "trials": len(recs),
            "success_rate": len(ok) / len(recs),
            "smooth_rate": sum(r["label"] == "smooth" for r in recs) / len(recs),
            "mean_time_s": mean("time_s"),
            "mean_base_distance_m": mean("base_distance_m"),
            "mean_base_rotation_rad": mean("base_rotation_rad"),
            "mean_energy_J": mean("energy_J"),
            "mean_energy_arm_J": mean("energy_arm_J"),
            "mean_energy_base_J": mean("energy_base_J"),
            "success_mean_time_s": mean("time_s", ok),
            "success_mean_base_distance_m": mean("base_distance_m", ok),
            "success_mean_energy_J": mean("energy_J", ok),
            "mean_base_moves": float(np.mean([r["base_moves_total"] for r in recs])),
            "status": status,
            "violations": safety,
            "violations_total": sum(safety.values()),
            "guard_refused": sum(sum(r["guard"]["refused"].values()) for r in recs),
        }
    return out


def _upright_pose(model: Any, xy: Sequence[float], yaw: float, table_top: float) -> np.ndarray:
    """T_world_object (4, 4): upright, heading ``yaw``, footprint centre at ``xy``."""
    v = np.asarray(model.vertices)
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    centre = 0.5 * (v[:, :2].min(axis=0) + v[:, :2].max(axis=0))
    T[:2, 3] = np.asarray(xy) - T[:2, :2] @ centre
    T[2, 3] = table_top - float(v[:, 2].min()) + 0.001
    return T


def fetch_scene(spec: FetchTrial, model: Any, config: FetchConfig) -> tuple[Any, np.ndarray]:
    """The trial's (SceneConfig, T_world_object (4, 4)) for the library model of the target."""
    from mobigrasp.sim import SceneConfig
    from mobigrasp.sim.scene import TableConfig

    table = TableConfig(size=config.table_size)
    scene = SceneConfig(
        seed=spec.seed,
        objects=(spec.target,),
        resting="upright",
        robot_pose=spec.start,
        arm_q=config.arm_q,
        settle_time=config.settle_time,
        table=table,
        camera=config.camera(),
    )
    return scene, _upright_pose(model, spec.target_xy, spec.target_yaw, table.height)


def run_fetch_trial(spec: FetchTrial, library_root: str, config: FetchConfig) -> dict[str, Any]:
    """Run one trial in a fresh simulation; a JSON-ready record (picklable job)."""
    import warnings

    from mobigrasp.experiments.fetch_run import fetch_in_cell
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline import load_objects, pipeline_preset
    from mobigrasp.sim import SimCell, SimWorld

    os.environ.setdefault("MUJOCO_GL", "egl")
    t0 = time.perf_counter()
    models, grasps = load_objects(ObjectLibrary(library_root))
    scene, T = fetch_scene(spec, models[spec.target], config)
    pipeline = pipeline_preset("default", base_tolerance=config.base_tolerance)
    record: dict[str, Any] = {
        **{k: v for k, v in dataclasses.asdict(spec).items()},
        "placement_T_world_object": T.tolist(),
        "pipeline_config": to_mapping(pipeline),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        world = SimWorld(scene, [models[spec.target]], placements={spec.target: T})
        with SimCell(world) as cell:
            record.update(
                fetch_in_cell(cell, world, spec, models, grasps, pipeline, config.baseline_standoff)
            )
    record["wall_s"] = time.perf_counter() - t0
    return record
