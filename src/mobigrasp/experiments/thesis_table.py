"""The thesis' grasp experiment in simulation (its Table 7.1), for our pipeline and its recipe.

Protocol (thesis chapter 7, reproduced): one object at a time stands upright on the table; in
every trial its position and heading change (drawn from the trial's seed: position uniform in
``ExperimentConfig.region`` of the table, heading uniform); DORA starts with its arm folded
and the gripper in front of the table, ``gripper_standoff`` (30 cm) from its edge. The pipeline
sees, localises, perceives, chooses, moves and grasps; the grasp is classified as failure /
non-smooth / smooth from the simulator's ground truth (:mod:`mobigrasp.pipeline.outcome`), and
again from the robot's sensors alone (:mod:`mobigrasp.pipeline.sensor_outcome`); the summary
says how often the two agree. Our pipeline and the thesis' recipe run on the same seeds, so both
see the same placements and the same sensor noise.

The thesis used a bottle, a medicine box and two milk cartons. The library has one carton
model, so the second carton is the same carton half full (``carton_half``: 0.75 kg instead of
1.5 kg); both are recognised as ``carton`` (identical shapes cannot be told apart).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from mobigrasp.config import bounds, to_mapping, validate
from mobigrasp.errors import ConfigError

__all__ = [
    "CONDITIONS",
    "THESIS_REAL_ROBOT",
    "THESIS_ROWS",
    "YCB_ROWS",
    "ExperimentConfig",
    "TrialSpec",
    "experiment_conditions",
    "run_trial",
    "sensor_agreement",
    "summarise",
    "trial_scene",
    "trial_specs",
]

#: The thesis' own real-robot result (Table 7.1, average over its four objects).
THESIS_REAL_ROBOT = {"success_rate": 0.6875, "smooth_rate": 0.3375}

#: (row name, object in the simulation, library object the pipeline is asked for, mass [kg]
#: override of the simulated object or None).
THESIS_ROWS: tuple[tuple[str, str, str, float | None], ...] = (
    ("bottle", "bottle", "bottle", None),
    ("medicine_box", "medicine_box", "medicine_box", None),
    ("carton", "carton", "carton", None),
    ("carton_half", "carton", "carton", 0.75),
)
YCB_ROWS: tuple[tuple[str, str, str, float | None], ...] = tuple(
    (n, n, n, None)
    for n in ("003_cracker_box", "004_sugar_box", "005_tomato_soup_can", "006_mustard_bottle")
)


@dataclass(frozen=True)
class ExperimentConfig:
    """Trial settings shared by every trial.

    Attributes:
        region: (x_min, x_max, y_min, y_max) [m] of the object's position in the table frame
            (table centre, x along its length, y towards the far side from the robot).
        gripper_standoff: [m] the folded gripper's distance in front of the table's edge.
        camera_mode: ZED2 mode of the rendered frames.
        settle_time: [s] physics before the first frame.
        depth_sigma_px: the ZED2's disparity noise [px] (None: the simulation's default, 0.2).
        camera_distance: [m] the camera moved along its line of sight to this distance from
            the point it looks at (None: where the simulation puts it, 1.5 m).
        table_friction: the sliding friction between the table and the objects (None: the
            objects' own, 0.8 for the thesis' objects).
        tag_error: (offset [m], yaw [deg]) of error in every base pose from the tags, in a
            direction drawn from the trial's seed, as :attr:`TrialSpec.loc_error` adds it (a
            trial's own ``loc_error``, when it has one, takes its place).
        conditions: the name of the conditions these are (:data:`CONDITIONS`), for reports.
    """

    region: tuple[float, float, float, float] = (-0.35, 0.35, -0.30, 0.15)
    gripper_standoff: float = field(default=0.30, metadata=bounds(0.0, 2.0))
    camera_mode: str = "1280x720"
    settle_time: float = field(default=1.0, metadata=bounds(0.0, 30.0))
    depth_sigma_px: float | None = field(default=None, metadata=bounds(0.0, 10.0))
    camera_distance: float | None = field(default=None, metadata=bounds(0.5, 10.0))
    table_friction: float | None = field(default=None, metadata=bounds(0.0, 5.0))
    tag_error: tuple[float, float] = field(default=(0.0, 0.0), metadata=bounds(0.0, 45.0))
    conditions: str = "default"

    def __post_init__(self) -> None:
        validate(self)

    def camera(self) -> Any:
        """The trial's :class:`~mobigrasp.sim.camera.CameraConfig`."""
        from mobigrasp.sim.camera import CameraConfig

        cam = CameraConfig(mode=self.camera_mode)
        if self.depth_sigma_px is not None:
            cam = dataclasses.replace(
                cam, noise=dataclasses.replace(cam.noise, sigma_disparity_px=self.depth_sigma_px)
            )
        if self.camera_distance is not None:
            p, t = np.asarray(cam.position), np.asarray(cam.target)
            p = t + (p - t) * (self.camera_distance / float(np.linalg.norm(p - t)))
            cam = dataclasses.replace(cam, position=(float(p[0]), float(p[1]), float(p[2])))
        return cam


#: Named simulated conditions of the experiment (``thesis-table --conditions NAME``): the
#: ExperimentConfig fields each sets; ``default`` is the simulation as it is. docs/results/
#: calibration.md gives every value of ``thesis`` with its source and its measured effect.
CONDITIONS: dict[str, dict[str, Any]] = {
    "default": {},
    # the ZED2 1.2 m from the point it looks at instead of 1.5 m, along the same line of sight
    "thesis": {"camera_distance": 1.2},
}


def experiment_conditions(name: str, **fields: Any) -> ExperimentConfig:
    """The ExperimentConfig of the named conditions, with ``fields`` laid over them."""
    if name not in CONDITIONS:
        raise ConfigError(f"unknown conditions {name!r}; choose from {', '.join(CONDITIONS)}")
    return ExperimentConfig(**{**CONDITIONS[name], **fields, "conditions": name})


@dataclass(frozen=True)
class TrialSpec:
    """One trial: table row, trial number, seed and preset.

    Attributes:
        wrist: the pipeline runs its wrist step (look from the pre-grasp, then grasp).
        loc_error: (offset [m], yaw [deg]) added to every base pose from the tags, in a
            direction drawn from the seed (the localisation stress test); (0, 0): none.
        resting: ``upright`` (as modelled, the thesis' protocol) or ``stable``: one of the
            object's resting poses on a plane, drawn with their probabilities (a flat box
            lies flat, a can may lie on its side).
    """

    row: str
    sim_object: str
    target: str
    mass: float | None
    trial: int
    seed: int
    preset: str
    wrist: bool = False
    loc_error: tuple[float, float] = (0.0, 0.0)
    resting: Literal["upright", "stable"] = "upright"

    @property
    def variant(self) -> str:
        """The summary's key: ``ours`` / ``thesis``, ``_no_wrist`` where a wrist variant of
        the same preset runs beside, ``@<cm>cm<deg>deg`` with a localisation error."""
        name = {"default": "ours", "thesis": "thesis"}.get(self.preset, self.preset)
        if self.loc_error != (0.0, 0.0):
            name += f"@{100 * self.loc_error[0]:g}cm{self.loc_error[1]:g}deg"
        return name


def trial_specs(
    rows: Sequence[tuple[str, str, str, float | None]],
    trials: int,
    seed: int,
    presets: Sequence[str] = ("default", "thesis"),
    only: Sequence[str] | None = None,
    *,
    wrist: bool = False,
    loc_errors: Sequence[tuple[float, float]] = ((0.0, 0.0),),
) -> list[TrialSpec]:
    """Every (row, trial, preset), the seed shared by the presets of one (row, trial).

    Trial k of the i-th row of ``rows`` has seed ``seed * 100000 + 1000 i + k``. ``only``: run
    just these rows (by name); they keep the seeds they have in the whole table, so a subset
    reruns exactly those trials of a full run. ``wrist``: the ``default`` preset runs twice,
    with its wrist step and without. ``loc_errors``: every trial once per (offset [m], yaw
    [deg]) of injected localisation error, on the same seed.
    """
    if trials < 1:
        raise ConfigError(f"trials must be >= 1, got {trials}")
    names = [r[0] for r in rows]
    unknown = [o for o in (only or ()) if o not in names]
    if unknown:
        raise ConfigError(f"unknown row(s) {', '.join(unknown)}; the rows are {', '.join(names)}")
    variants = [
        (p, w) for p in presets for w in ((True, False) if wrist and p == "default" else (False,))
    ]
    return [
        TrialSpec(
            r[0],
            r[1],
            r[2],
            r[3],
            k,
            int(seed) * 100_000 + 1000 * i + k,
            p,
            w,
            (float(e[0]), float(e[1])),
        )
        for i, r in enumerate(rows)
        if only is None or r[0] in only
        for k in range(trials)
        for e in loc_errors
        for p, w in variants
    ]


def _placement(
    model: Any,
    rng: np.random.Generator,
    table: Any,
    region: tuple[float, float, float, float],
    resting: str = "upright",
) -> np.ndarray:
    """T_world_object (4, 4): upright (or in a resting pose drawn with its probability, for
    ``resting="stable"``), heading uniform, footprint centre uniform in ``region``."""
    x = rng.uniform(region[0], region[1])
    y = rng.uniform(region[2], region[3])
    yaw = rng.uniform(-np.pi, np.pi)
    T_rest = np.eye(4)
    if resting == "stable":
        rest = model.rest_poses()
        T_rest = np.asarray(rest.T[rng.choice(len(rest.T), p=rest.prob / rest.prob.sum())])
    c, s = np.cos(yaw), np.sin(yaw)
    v = np.asarray(model.vertices) @ T_rest[:3, :3].T
    centre = 0.5 * (v[:, :2].min(axis=0) + v[:, :2].max(axis=0))
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ T_rest[:3, :3]
    T[:2, 3] = np.array([table.center[0] + x, table.center[1] + y]) - T[:2, :2] @ centre
    T[2, 3] = table.height - float(v[:, 2].min()) + 0.001
    return T


def trial_scene(
    spec: TrialSpec, model: Any, experiment: ExperimentConfig
) -> tuple[Any, Any, np.ndarray]:
    """The trial's simulated cell: (SceneConfig, the simulated object, T_world_object (4, 4)).

    ``model`` is the library's model of ``spec.sim_object``; the simulated object is that model
    named ``spec.target`` with the trial's mass. Build the world with
    ``SimWorld(scene, [sim_model], placements={spec.target: T})``: the same cell, placement and
    sensor noise as :func:`run_trial` (a failed trial's scene can be rebuilt from its seed).
    """
    from mobigrasp.robot.specs import DoraSpec
    from mobigrasp.sim import SceneConfig

    sim_model = model
    if spec.mass is not None:
        from mobigrasp.objects import physical_properties

        phys, _ = physical_properties(
            sim_model.to_trimesh(), mass=spec.mass, friction=sim_model.physical.friction
        )
        sim_model = dataclasses.replace(sim_model, physical=phys)
    sim_model = dataclasses.replace(sim_model, name=spec.target)
    dora = DoraSpec()
    ready_reach = dora.arm_mount_xy[0] + 0.25  # the folded flange, ahead of the base centre
    base_scene = SceneConfig()
    table = base_scene.table
    y_base = table.center[1] - table.size[1] / 2 - experiment.gripper_standoff - ready_reach
    scene = SceneConfig(
        seed=spec.seed,
        objects=(spec.target,),
        resting="upright",
        robot_pose=(table.center[0], y_base, np.pi / 2),
        settle_time=experiment.settle_time,
        camera=experiment.camera(),
    )
    if experiment.table_friction is not None:
        scene = dataclasses.replace(
            scene,
            table=dataclasses.replace(
                scene.table, friction=experiment.table_friction, friction_governs=True
            ),
        )
    rng = np.random.default_rng(spec.seed)
    T = _placement(sim_model, rng, table, experiment.region, spec.resting)
    return scene, sim_model, T


def run_trial(
    spec: TrialSpec,
    library_root: str,
    experiment: ExperimentConfig,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run one trial in a fresh simulation; a JSON-ready record of it (picklable job)."""
    import warnings

    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline import load_objects, pipeline_preset, run_grasp
    from mobigrasp.pipeline.parts import BiasedLocalizer, PipelineParts, default_parts
    from mobigrasp.sim import SimCell, SimWorld

    os.environ.setdefault("MUJOCO_GL", "egl")  # workers (local pool, Ray) render headless
    t0 = time.perf_counter()
    lib = ObjectLibrary(library_root)
    models, grasps = load_objects(lib)
    scene, sim_model, T = trial_scene(spec, models[spec.sim_object], experiment)
    wrist = {"wrist": {**(overrides or {}).get("wrist", {}), "enabled": spec.wrist}}
    config = pipeline_preset(spec.preset, **{**(overrides or {}), **wrist})
    record: dict[str, Any] = {
        "row": spec.row,
        "object": spec.target,
        "sim_object": spec.sim_object,
        "mass_kg": float(sim_model.physical.mass),
        "trial": spec.trial,
        "seed": spec.seed,
        "preset": spec.preset,
        "variant": spec.variant,
        "wrist_step": spec.wrist,
        "loc_error": list(spec.loc_error),
        "resting": spec.resting,
        "placement_T_world_object": T.tolist(),
        "robot_start": list(scene.robot_pose),
        "config": to_mapping(config),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        world = SimWorld(scene, [sim_model], placements={spec.target: T})
        with SimCell(world) as cell:
            parts = default_parts(cell, config)
            loc_error = spec.loc_error if spec.loc_error != (0.0, 0.0) else experiment.tag_error
            if loc_error != (0.0, 0.0):
                err = np.random.default_rng([spec.seed, 7])  # the same for every preset
                heading = err.uniform(-np.pi, np.pi)
                yaw = np.radians(loc_error[1]) * err.choice([-1.0, 1.0])
                biased = BiasedLocalizer(parts.localizer, loc_error[0], heading, yaw)
                parts = PipelineParts(parts.segmenter, biased)
            result = run_grasp(cell, spec.target, models, grasps, config, parts=parts)
    record.update(result.to_dict())
    record["label"] = result.outcome.label if result.outcome is not None else "failure"
    record["label_sensors"] = (
        None if result.outcome_sensors is None else result.outcome_sensors.label
    )
    record["seconds"] = time.perf_counter() - t0
    return record


def sensor_agreement(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """How often the sensors' class matches the ground truth's, over the executed trials:
    ``compared``, ``agree``, ``rate`` (None when nothing was executed) and ``pairs`` (counts
    of ``"<truth> / <sensors>"``)."""
    done = [r for r in records if r.get("label_sensors") is not None]
    pairs: dict[str, int] = {}
    for r in done:
        key = f"{r['label']} / {r['label_sensors']}"
        pairs[key] = pairs.get(key, 0) + 1
    agree = sum(r["label"] == r["label_sensors"] for r in done)
    return {
        "compared": len(done),
        "agree": agree,
        "rate": agree / len(done) if done else None,
        "pairs": dict(sorted(pairs.items())),
    }


def _variant_key(r: dict[str, Any], paired: set[str]) -> str:
    """A record's summary key; a variant run without the wrist step beside the same with it
    is ``<name>_no_wrist``."""
    key = str(r.get("variant", {"default": "ours"}.get(r["preset"], r["preset"])))
    if key not in paired or r.get("wrist_step"):
        return key
    base, at, error = key.partition("@")
    return f"{base}_no_wrist{at}{error}"


def summarise(records: Sequence[dict[str, Any]], rows: Sequence[str]) -> dict[str, Any]:
    """Per variant (``ours``, ``thesis``; see :attr:`TrialSpec.variant`) and row: counts of
    failure / non-smooth / smooth, the rates, and how often the sensors' judgement agrees
    with the ground truth; with the wrist step, the median correction it made."""
    out: dict[str, Any] = {}
    paired = {str(r.get("variant")) for r in records if r.get("wrist_step")}
    keys: list[str] = []
    for r in records:
        k = _variant_key(r, paired)
        if k not in keys:
            keys.append(k)
    for key in keys:
        recs = [r for r in records if _variant_key(r, paired) == key]
        preset = recs[0]["preset"]
        per_row = {}
        for row in rows:
            rr = [r for r in recs if r["row"] == row]
            counts = {
                lab: sum(r["label"] == lab for r in rr)
                for lab in ("failure", "non-smooth", "smooth")
            }
            per_row[row] = {**counts, "trials": len(rr)}
        n = len(recs)
        ok = sum(r["label"] != "failure" for r in recs)
        smooth = sum(r["label"] == "smooth" for r in recs)
        out[key] = {
            "preset": preset,
            "trials": n,
            "success_rate": ok / n,
            "smooth_rate": smooth / n,
            "non_smooth_rate": (ok - smooth) / n,
            "failure_rate": (n - ok) / n,
            "rows": per_row,
            "sensor_agreement": sensor_agreement(recs),
            "stopped": sum(r["status"] == "stopped" for r in recs),
            "joint_limit_violations": sum(
                r["safety"].get("joint_limit_violations", 0) for r in recs
            ),
            "speed_limit_violations": sum(
                r["safety"].get("speed_limit_violations", 0) for r in recs
            ),
            "robot_table_collisions": sum(
                r["safety"].get("robot_table_collisions", 0) for r in recs
            ),
            "mean_base_distance_m": float(
                np.mean([r["plan"].get("base_distance_m", 0.0) for r in recs if r["plan"]] or [0.0])
            ),
            "mean_arm_joint_travel_rad": float(
                np.mean(
                    [r["plan"].get("arm_joint_travel_rad", 0.0) for r in recs if r["plan"]] or [0.0]
                )
            ),
        }
        looked = [r["wrist"] for r in recs if r.get("wrist")]
        if any(r.get("wrist_step") for r in recs):
            out[key]["wrist_steps"] = len(looked)
            out[key]["wrist_correction_mm_median"] = (
                float(np.median([w["correction_mm"] for w in looked])) if looked else None
            )
            out[key]["wrist_correction_deg_median"] = (
                float(np.median([w["correction_deg"] for w in looked])) if looked else None
            )
            out[key]["wrist_stopped"] = sum(
                r["status"] == "stopped" and "wrist" in str(r.get("reason", "")) for r in recs
            )
    return out
