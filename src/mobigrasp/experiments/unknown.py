"""Grasping objects the library does not hold (``mobigrasp experiment unknown``).

Each trial draws one procedural shape (:mod:`mobigrasp.objects.shapes`) of a family with a
held-out seed (never 0, the set the project is developed against), puts it on the table in one
of its stable resting poses (drawn with their probabilities, at a random place and heading, as
``experiment objects`` does) and asks the pipeline for ``unknown``: the largest detection
identification does not know is grasped from its partial cloud
(:class:`~mobigrasp.pipeline.unknown.PartialCloudGrasper`, the completion tested against the
frame's depth image): ``partial``
with the mirror completion, ``partial_none`` without it (``completion = "none"``).

The same trial runs again, in a fresh simulation with the same seed, with grasps searched on the
shape's complete model (:func:`~mobigrasp.grasping.generate_grasps`) and moved into the camera by
the object's true pose from the simulator: the upper bound of what a better view or a better
shape estimate could give. Everything else (segmentation, planning, safety, execution, the
outcome's classes) is the pipeline's own for both.

Identification runs against the library given (``--library``); by default against none, so
that the measurement is the grasping, not the open-set identification (a trial whose object is
named after a library object stops, "no detection was identified as unknown").
"""

from __future__ import annotations

import os
import time
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import ConfigError
from mobigrasp.experiments.objects import summarise_objects
from mobigrasp.experiments.thesis_table import ExperimentConfig, TrialSpec, trial_scene

__all__ = [
    "VARIANTS",
    "CompleteModelGrasper",
    "UnknownTrial",
    "run_unknown_trial",
    "summarise_unknown",
    "unknown_trials",
]

#: The grasp sources a trial can compare: the partial cloud completed by a mirror plane (the
#: default search), the partial cloud alone (``completion = "none"``), the complete model.
VARIANTS = ("partial", "partial_none", "complete")


@dataclass(frozen=True)
class UnknownTrial:
    """One trial: the shape family, its trial number, and the seed of placement, noise and
    shape (the shape's own seed is ``seed + 1``, never 0)."""

    family: str
    trial: int
    seed: int

    @property
    def shape_seed(self) -> int:
        return self.seed + 1

    @property
    def name(self) -> str:
        return f"{self.family}_s{self.shape_seed}"


def unknown_trials(families: Sequence[str], trials: int, seed: int) -> list[UnknownTrial]:
    """Every (family, trial); trial k of ``family`` has seed
    ``seed * 100000 + 1000 * (crc32(family) % 100) + k``, whatever families run beside it."""
    from mobigrasp.objects.shapes import SHAPE_FAMILIES

    if not families:
        raise ConfigError(f"give at least one family; known: {', '.join(SHAPE_FAMILIES)}")
    bad = [f for f in families if f not in SHAPE_FAMILIES]
    if bad:
        raise ConfigError(
            f"unknown shape famil{'y' if len(bad) == 1 else 'ies'} {', '.join(bad)}; known: "
            f"{', '.join(SHAPE_FAMILIES)}"
        )
    dup = sorted({f for f in families if list(families).count(f) > 1})
    if dup:
        raise ConfigError(f"famil(ies) {', '.join(dup)} given more than once")
    if not 1 <= trials <= 999:
        raise ConfigError(f"trials must be in [1, 999], got {trials}")
    return [
        UnknownTrial(f, k, int(seed) * 100_000 + 1000 * (zlib.crc32(f.encode()) % 100) + k)
        for f in families
        for k in range(trials)
    ]


@dataclass(frozen=True)
class CompleteModelGrasper:
    """The upper bound's part: the complete model's grasps (object frame) at the object's true
    pose, ``T_camera_world @ T_world_object`` from the simulator; its volume is the model's
    surface there."""

    grasps_object: Any  # GraspSet, frame "object"
    model_points: NDArray[np.float64]
    T_camera_object: NDArray[np.float64]
    seconds: float

    def grasps(
        self, detection: Any, camera_frame: str, plane: Any, gripper: Any, frame: Any
    ) -> Any:
        from mobigrasp.geometry import RigidTransform
        from mobigrasp.pipeline.unknown import UnknownTarget

        T = RigidTransform.from_matrix_projected(self.T_camera_object, camera_frame, "object")
        volume = T.transform_points(self.model_points)
        return UnknownTarget(
            self.grasps_object.transformed(T),
            volume,
            f"{len(self.grasps_object)} grasps on the complete model ({self.seconds:.2f} s), "
            "at the true pose",
        )


def _candidates(library_root: str | None) -> tuple[dict[str, Any], dict[str, Any]]:
    if library_root is None:
        return {}, {}
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline import load_objects

    models, grasps = load_objects(ObjectLibrary(library_root))
    return dict(models), dict(grasps)


def run_unknown_trial(
    trial: UnknownTrial,
    library_root: str | None,
    experiment: ExperimentConfig,
    variants: Sequence[str] = VARIANTS,
) -> list[dict[str, Any]]:
    """Run ``trial`` once per variant, each in a fresh simulation on the same seed; one
    JSON-ready record per variant (a picklable job)."""
    import warnings

    from mobigrasp.grasping import GraspConfig, PartialGraspConfig, generate_grasps, rg6
    from mobigrasp.objects.shapes import shape_object
    from mobigrasp.pipeline import pipeline_preset, run_grasp
    from mobigrasp.pipeline.unknown import PartialCloudGrasper
    from mobigrasp.sim import SimCell, SimWorld

    os.environ.setdefault("MUJOCO_GL", "egl")
    model = shape_object(trial.family, trial.shape_seed, name=trial.name)
    models, grasps = _candidates(library_root)
    spec = TrialSpec(
        trial.family,
        trial.name,
        trial.name,
        None,
        trial.trial,
        trial.seed,
        "default",
        resting="stable",
    )
    scene, sim_model, T = trial_scene(spec, model, experiment)
    config = pipeline_preset("default")
    complete_s, complete = 0.0, None
    if "complete" in variants:
        t0 = time.perf_counter()
        complete = generate_grasps(model, rg6(), GraspConfig(), seed=trial.seed)
        complete_s = time.perf_counter() - t0
    out = []
    for variant in variants:
        t0 = time.perf_counter()
        record: dict[str, Any] = {
            "row": trial.family,
            "object": trial.name,
            "family": trial.family,
            "shape_seed": trial.shape_seed,
            "mass_kg": float(sim_model.physical.mass),
            "trial": trial.trial,
            "seed": trial.seed,
            "preset": "default",
            "variant": variant,
            "resting": "stable",
            "placement_T_world_object": T.tolist(),
            "library_candidates": sorted(models),
        }
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            world = SimWorld(scene, [sim_model], placements={trial.name: T})
            with SimCell(world) as cell:
                mode: Literal["mirror", "none"] = "none" if variant == "partial_none" else "mirror"
                part: Any = PartialCloudGrasper(
                    PartialGraspConfig(completion=mode), seed=trial.seed
                )
                if variant == "complete":
                    assert cell.observer is not None and complete is not None
                    T_camera_object = (
                        cell.T_world_camera.inverse() @ cell.observer.T_world_object(trial.name)
                    ).matrix
                    part = CompleteModelGrasper(
                        complete, np.asarray(model.points), T_camera_object, complete_s
                    )
                result = run_grasp(cell, "unknown", models, grasps, config, unknown=part)
        record.update(result.to_dict())
        record["label"] = result.outcome.label if result.outcome is not None else "failure"
        record["label_sensors"] = (
            None if result.outcome_sensors is None else result.outcome_sensors.label
        )
        record["search_s"] = _search_seconds(record, variant, complete_s)
        record["seconds"] = time.perf_counter() - t0
        out.append(record)
    return out


def _search_seconds(record: dict[str, Any], variant: str, complete_s: float) -> float | None:
    """[s] the grasp search of the trial: the partial cloud's stage, or the complete model's
    generation (done once per trial, before the simulation)."""
    if variant == "complete":
        return complete_s
    times = [s["seconds"] for s in record["stages"] if s["stage"] == "grasps from the cloud"]
    return float(times[0]) if times else None


def summarise_unknown(records: Sequence[dict[str, Any]], families: Sequence[str]) -> dict[str, Any]:
    """Per variant (``partial``, ``partial_none``, ``complete``) and family: the
    experiment-objects summary (success, smooth, failure reasons, planning times, safety
    counts) plus the grasp search's median and max time [s] and how many trials got no
    grasp at all."""
    out = summarise_objects(records, families)
    for key, s in out.items():
        recs = [r for r in records if r.get("variant") == key]
        for row in [None, *families]:
            rr = [r for r in recs if row is None or r["row"] == row]
            t = [r["search_s"] for r in rr if r.get("search_s") is not None]
            target = s if row is None else s["rows"][row]
            target["search_s_median"] = float(np.median(t)) if t else None
            target["search_s_max"] = float(np.max(t)) if t else None
            target["no_grasp"] = sum(
                any(
                    st["stage"] == "grasps from the cloud" and st["status"] != "ok"
                    for st in r["stages"]
                )
                for r in rr
            )
            target["success_rate"] = (
                sum(r["label"] != "failure" for r in rr) / len(rr) if rr else None
            )
            target["smooth_rate"] = (
                sum(r["label"] == "smooth" for r in rr) / len(rr) if rr else None
            )
    return {k: out[k] for k in VARIANTS if k in out}
