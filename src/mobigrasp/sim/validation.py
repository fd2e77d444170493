"""Physics validation of stored grasps: a floating RG6 grasps, lifts and shakes the object.

Each trial (see docs/simulation.md, "RG6 gripper and contact settings"):

1. the object rests on a pedestal under gravity (:mod:`mobigrasp.sim.grasp_scene`); the hand
   starts ``pregrasp_distance`` behind the grasp along its approach, open to the grasp's width
   plus ``clearance``;
2. it approaches along the grasp's x, closes with the grip force, lifts the object off the
   pedestal (whose contacts then go away), and shakes it: along and about each axis of the grasp
   frame in turn, a windowed sine of ``shake_amplitude`` / ``shake_angle``;
3. success: at the end both pads still touch the object.

A grasp's ``sim_success`` is the fraction of its trials that reached a physical outcome
(held, missed, dropped, slipped, the pre-grasp pose collides) and held. A grasp that could not
be tested keeps NaN, "no physics evidence", exactly as a grasp never validated, and is never
stored as a failure (0): the object does not rest on the pedestal, it is heavier than the
friction capacity (with ``skip_infeasible``), its width is outside the stroke, or every trial
went numerically unstable. :meth:`ValidationResult.check_tested` raises for them.

Trials after the first perturb the object's pose (the hand aims at the nominal pose while the
object sits up to ``position_noise`` / ``angle_noise`` away) and its friction (times
``1 +- friction_noise``), drawn from ``np.random.default_rng((seed, grasp, trial))``, so results
do not depend on the order or the parallelism of the runs.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from mobigrasp.config import bounds
from mobigrasp.errors import ConfigError, GraspError, SimulationError, UntestedGraspsError
from mobigrasp.grasping import gripper as _gripper
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.grasping.gripper import get_gripper, payload_shortfall
from mobigrasp.objects.model import ObjectModel
from mobigrasp.parallel import Backend, run_jobs
from mobigrasp.sim.grasp_scene import GraspScene, build_grasp_scene
from mobigrasp.sim.physics import ContactSettings
from mobigrasp.sim.rg6 import set_opening

__all__ = [
    "TrialRecord",
    "ValidationConfig",
    "ValidationResult",
    "friction_capacity",
    "validate_grasps",
    "validate_many",
]

SHAKE_AXES = ("x", "y", "z", "rot x", "rot y", "rot z")
#: trial reasons that are no physical outcome: such a trial tested nothing
UNSTABLE = "simulation unstable"


@dataclass(frozen=True)
class ValidationConfig:
    """Settings of physics grasp validation (lengths [m], angles [rad], times [s]).

    Attributes:
        trials: trials per grasp; the first is unperturbed.
        position_noise, angle_noise: largest object pose error per axis / about a random axis.
        friction_noise: relative friction change, uniform in ``[-f, f]``.
        grip_force: grip force [N] (within the gripper's range).
        clearance: extra opening beyond the grasp width before closing (clipped to the stroke).
        pregrasp_distance: start of the approach behind the grasp along -x.
        approach_speed: [m/s] along the approach.
        close_time, lift_time, hold_time: durations of closing, lifting and the final hold.
        lift_height: how far the object is lifted off the pedestal.
        shake_amplitude, shake_angle: translation and rotation amplitude of the shake.
        shake_frequency: [Hz] of the shake's sine.
        shake_duration: total shake time, split over the six axes and rounded to whole cycles
            of ``shake_frequency`` per axis, at least one (0: no shake).
        gripper: gripper name (only linkage grippers are simulated: ``rg6``).
        skip_infeasible: report objects heavier than the friction capacity without simulating
            (their grasps stay untested, NaN).
        pedestal_blocks_hand: the pedestal collides with the hand too (physically honest);
            False makes it support the object only, so grasps from below are not penalised.
        contact: solver and contact settings.
    """

    trials: int = field(default=5, metadata=bounds(1, 1000))
    position_noise: float = field(default=0.003, metadata=bounds(0.0, 0.05))
    angle_noise: float = field(default=float(np.deg2rad(3.0)), metadata=bounds(0.0, 0.5))
    friction_noise: float = field(default=0.2, metadata=bounds(0.0, 0.9))
    grip_force: float = field(default=120.0, metadata=bounds(1.0, 1000.0))
    clearance: float = field(default=0.02, metadata=bounds(0.0, 0.1))
    pregrasp_distance: float = field(default=0.06, metadata=bounds(0.0, 0.5))
    approach_speed: float = field(default=0.3, metadata=bounds(0.01, 2.0))
    close_time: float = field(default=0.4, metadata=bounds(0.05, 5.0))
    lift_height: float = field(default=0.06, metadata=bounds(0.0, 0.5))
    lift_time: float = field(default=0.3, metadata=bounds(0.05, 5.0))
    shake_amplitude: float = field(default=0.02, metadata=bounds(0.0, 0.2))
    shake_angle: float = field(default=0.25, metadata=bounds(0.0, 1.5))
    shake_frequency: float = field(default=2.0, metadata=bounds(0.1, 20.0))
    shake_duration: float = field(default=3.0, metadata=bounds(0.0, 60.0))
    hold_time: float = field(default=0.2, metadata=bounds(0.0, 5.0))
    gripper: str = "rg6"
    skip_infeasible: bool = True
    pedestal_blocks_hand: bool = True
    contact: ContactSettings = field(default_factory=ContactSettings)


@dataclass(frozen=True)
class TrialRecord:
    """One trial of one grasp.

    Attributes:
        grasp, trial: indices.
        success: the object was held at the end.
        reason: ``held`` or what went wrong (``missed``, ``dropped while shaking (rot x)``, ...).
        offset: (3,) [m] object position error applied, object frame.
        rotation: (3,) [rad] object orientation error applied (rotation vector), object frame.
        friction_scale: factor applied to the object's friction.
        slip: [m] how far the object moved in the hand between lift-off and the end (None when
            it never lifted).
        width: [m] measured opening at the end (None when the simulation went unstable).
        sim_time: [s] simulated time of the trial.
    """

    grasp: int
    trial: int
    success: bool
    reason: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction_scale: float = 1.0
    slip: float | None = None
    width: float | None = None
    sim_time: float = 0.0


@dataclass(frozen=True)
class ValidationResult:
    """Validation of one object's grasps.

    Attributes:
        object_name, gripper: what was validated.
        grasps: the input grasps with ``sim_success`` filled in: the fraction of the trials
            with a physical outcome that held; NaN for a grasp that could not be tested.
        reasons: one summary per grasp (``held 5/5``, ``wider than the stroke ...``).
        trials: every trial's record (none for grasps that were not simulated).
        object_reason: why the whole object could not be validated or held (None if fine).
        wall_time: [s] spent.
    """

    object_name: str
    gripper: str
    grasps: GraspSet
    reasons: tuple[str, ...]
    trials: tuple[TrialRecord, ...]
    object_reason: str | None
    wall_time: float

    @property
    def sim_success(self) -> NDArray[np.float64]:
        """(N,) success rate per grasp in [0, 1]; NaN where the grasp could not be tested."""
        return self.grasps.sim_success

    @property
    def tested(self) -> NDArray[np.bool_]:
        """(N,) whether each grasp was tested in physics (its ``sim_success`` is a number)."""
        return np.isfinite(self.sim_success)

    def check_tested(self) -> None:
        """Raise when any grasp could not be tested.

        Raises:
            UntestedGraspsError: naming how many grasps and why (the object's reason, or the
                grasps' reasons); they are NaN in ``sim_success``, not failures.
        """
        untested = np.nonzero(~self.tested)[0]
        n, k = len(self.grasps), len(untested)
        if k == 0:
            return
        if k == n and self.object_reason is not None:
            raise UntestedGraspsError(
                f"object {self.object_name!r} was not validated: {self.object_reason}; its {n} "
                "grasps are untested (NaN: no physics evidence), not failures"
            )
        counts = Counter(self.reasons[i] for i in untested).most_common()
        why = "; ".join(f"{r} ({c})" for r, c in counts[:3])
        more = f"; {len(counts) - 3} more reasons" if len(counts) > 3 else ""
        raise UntestedGraspsError(
            f"{k} of {n} grasps of {self.object_name!r} could not be tested: {why}{more}; they "
            "are untested (NaN: no physics evidence), not failures"
        )

    def summary(self) -> dict[str, Any]:
        """A JSON-friendly summary (no per-trial records); ``mean_success`` over the tested
        grasps (None when none was)."""
        s = self.sim_success
        tested = self.tested
        return {
            "object": self.object_name,
            "gripper": self.gripper,
            "grasps": len(self.grasps),
            "tested": int(np.sum(tested)),
            "untested": int(np.sum(~tested)),
            "trials": len(self.trials),
            "mean_success": float(np.mean(s[tested])) if np.any(tested) else None,
            "held_any": int(np.sum(s[tested] > 0)),
            "object_reason": self.object_reason,
            "reasons": dict(Counter(r.reason for r in self.trials)),
            "wall_time": round(self.wall_time, 3),
        }

    def to_dict(self) -> dict[str, Any]:
        """Summary plus per-grasp success and reasons and every trial record."""
        return {
            **self.summary(),
            "sim_success": [None if np.isnan(v) else v for v in self.sim_success.tolist()],
            "grasp_reasons": list(self.reasons),
            "records": [asdict(r) for r in self.trials],
        }


def friction_capacity(model: ObjectModel, force: float) -> float:
    """[N] the largest weight two pads hold by friction alone: ``2 mu force``, mu the model's
    sliding friction (:func:`mobigrasp.grasping.gripper.friction_capacity`)."""
    return _gripper.friction_capacity(model.physical.friction[0], force)


def _mocap_path(T: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions (n, 3) and w-first quaternions (n, 4) of poses T (n, 4, 4)."""
    q = Rotation.from_matrix(T[:, :3, :3]).as_quat()
    return np.ascontiguousarray(T[:, :3, 3]), np.ascontiguousarray(q[:, [3, 0, 1, 2]])


def _translate(T: NDArray[np.float64], d: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.array(T)
    out[:3, 3] += d
    return out


def _line(T: NDArray[np.float64], d: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """(n, 4, 4) poses from T towards T translated by d [m], the last one at the end."""
    u = np.arange(1, n + 1) / n
    out = np.repeat(T[None], n, axis=0)
    out[:, :3, 3] += u[:, None] * d
    return out


def _shake(
    T_world_grasp: NDArray[np.float64],
    T_grasp_flange: NDArray[np.float64],
    axis: int,
    amplitude: float,
    cycles: int,
    n: int,
) -> NDArray[np.float64]:
    """(n, 4, 4) flange poses of a windowed sine along (axis 0-2) or about (3-5) a grasp axis."""
    u = np.arange(1, n + 1) / n
    a = amplitude * np.sin(2 * np.pi * cycles * u) * np.sin(np.pi * u)
    delta = np.repeat(np.eye(4)[None], n, axis=0)
    if axis < 3:
        delta[:, axis, 3] = a
    else:
        delta[:, :3, :3] = Rotation.from_rotvec(a[:, None] * np.eye(3)[axis - 3]).as_matrix()
    return np.einsum("ij,njk,kl->nil", T_world_grasp, delta, T_grasp_flange)


class _Trial:
    """Runs one trial on a scene; a small state machine over the phases."""

    def __init__(self, scene: GraspScene, cfg: ValidationConfig) -> None:
        self.scene, self.cfg = scene, cfg
        self.m = scene.model
        self.d = mujoco.MjData(self.m)
        self.dt = self.m.opt.timestep
        self.t = 0.0

    def _n(self, duration: float) -> int:
        return max(1, round(duration / self.dt))

    def _step(self, n: int = 1) -> None:
        mujoco.mj_step(self.m, self.d, nstep=n)
        self.t += n * self.dt

    def _unstable(self) -> bool:
        return bool(self.d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0) or not bool(
            np.all(np.isfinite(self.d.qpos))
        )

    def _move(self, poses: NDArray[np.float64], watch: bool = False) -> bool:
        """Drive the hand's mocap target through ``poses`` (n, 4, 4), one per step; with
        ``watch``, stop early and return False once no pad has touched the object for 0.1 s."""
        pos, quat = _mocap_path(poses)
        k = self.scene.mocap
        mocap_pos, mocap_quat = self.d.mocap_pos, self.d.mocap_quat
        lost = 0
        for i in range(len(poses)):
            mocap_pos[k] = pos[i]
            mocap_quat[k] = quat[i]
            mujoco.mj_step(self.m, self.d)
            if watch and i % 5 == 4:
                left, right = self.scene.pad_contacts(self.d)
                lost = 0 if (left or right) else lost + 5
                if lost * self.dt >= 0.1:
                    self.t += (i + 1) * self.dt
                    return False
        self.t += len(poses) * self.dt
        return True

    def run(
        self, T_world_grasp: NDArray[np.float64], width: float
    ) -> tuple[bool, str, float | None, float | None]:
        """(success, reason, slip [m], final width [m]) of a grasp aimed at ``T_world_grasp``."""
        s, cfg, g = self.scene, self.cfg, self.scene.gripper
        m, d = self.m, self.d
        s.set_pedestal(True, cfg.pedestal_blocks_hand)
        d.qpos[:] = s.qpos0
        w_close = float(np.clip(width, g.min_width, g.max_width))
        w_open = float(min(w_close + cfg.clearance, g.max_width))
        T_flange = T_world_grasp @ g.T_grasp_flange(w_close)
        approach = T_world_grasp[:3, 0]
        T_pre = _translate(T_flange, -cfg.pregrasp_distance * approach)
        pos, quat = _mocap_path(T_pre[None])
        d.qpos[s.hand_free_qpos : s.hand_free_qpos + 3] = pos[0]
        d.qpos[s.hand_free_qpos + 3 : s.hand_free_qpos + 7] = quat[0]
        d.mocap_pos[s.mocap], d.mocap_quat[s.mocap] = pos[0], quat[0]
        set_opening(m, d, s.names, w_open, g)
        if s.hand_object_penetration(d) > 0.003:
            return False, "pre-grasp pose collides", None, w_open
        # approach
        dist = cfg.pregrasp_distance
        self._move(_line(T_pre, dist * approach, self._n(dist / cfg.approach_speed)))
        # close
        d.ctrl[s.actuator] = g.min_width
        self._step(self._n(cfg.close_time))
        if self._unstable():
            return False, UNSTABLE, None, None
        left, right = s.pad_contacts(d)
        width_now = float(d.actuator_length[s.actuator])
        if not (left and right):
            return False, "missed (fingers closed without holding)", None, width_now
        # lift off the pedestal, then take the pedestal away
        up = np.array([0.0, 0.0, cfg.lift_height])
        held = self._move(_line(T_flange, up, self._n(cfg.lift_time)), watch=True)
        s.set_pedestal(False)
        T_lift = _translate(T_flange, up)
        if not held:
            return False, "dropped while lifting", None, self._width()
        T_hand_obj0 = np.linalg.inv(self._flange()) @ s.object_pose(d)
        # shake along and about each grasp axis
        if cfg.shake_duration > 0:
            cycles = max(1, round(cfg.shake_frequency * cfg.shake_duration / 6))
            seg = cycles / cfg.shake_frequency  # whole cycles per axis at the set frequency
            T_grasp_lift = _translate(T_world_grasp, up)
            T_gf = g.T_grasp_flange(w_close)
            for k, axis in enumerate(SHAKE_AXES):
                amplitude = cfg.shake_amplitude if k < 3 else cfg.shake_angle
                poses = _shake(T_grasp_lift, T_gf, k, amplitude, cycles, self._n(seg))
                if not self._move(poses, watch=True):
                    return False, f"dropped while shaking ({axis})", None, self._width()
        self._move(np.repeat(T_lift[None], self._n(cfg.hold_time), axis=0))
        if self._unstable():
            return False, UNSTABLE, None, None
        slip = float(
            np.linalg.norm(
                (np.linalg.inv(self._flange()) @ s.object_pose(d))[:3, 3] - T_hand_obj0[:3, 3]
            )
        )
        left, right = s.pad_contacts(d)
        if left and right:
            return True, "held", slip, self._width()
        if left or right:
            return False, "slipped out (one pad left)", slip, self._width()
        return False, "dropped", slip, self._width()

    def _width(self) -> float:
        return float(self.d.actuator_length[self.scene.actuator])

    def _flange(self) -> NDArray[np.float64]:
        b = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, self.scene.names.base)
        T = np.eye(4)
        T[:3, :3] = self.d.xmat[b].reshape(3, 3)
        T[:3, 3] = self.d.xpos[b]
        return T


def _perturbation(
    cfg: ValidationConfig, seed: int, grasp: int, trial: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """(offset (3,) [m], rotation vector (3,) [rad], friction scale) of one trial."""
    if trial == 0:
        return np.zeros(3), np.zeros(3), 1.0
    rng = np.random.default_rng((seed, grasp, trial))
    offset = rng.uniform(-cfg.position_noise, cfg.position_noise, 3)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    rotvec = axis * rng.uniform(-cfg.angle_noise, cfg.angle_noise)
    scale = 1.0 + rng.uniform(-cfg.friction_noise, cfg.friction_noise)
    return offset, rotvec, float(scale)


def _summarise(records: Sequence[TrialRecord]) -> str:
    n = len(records)
    counts = Counter(r.reason for r in records)
    return "; ".join(f"{reason} {c}/{n}" for reason, c in counts.most_common())


def validate_grasps(
    model: ObjectModel,
    grasps: GraspSet,
    config: ValidationConfig | None = None,
    *,
    seed: int = 0,
    progress: bool = False,
) -> ValidationResult:
    """Execute every grasp of ``grasps`` (object frame) on ``model`` in physics, ``trials`` times.

    What could not be tested is reported in ``object_reason`` / ``reasons`` with success NaN
    (untested), not raised and never 0: an object that does not rest on the pedestal, one the
    gripper cannot hold (heavier than its friction capacity, with ``skip_infeasible``), grasps
    whose width is outside the stroke, grasps whose every trial went unstable; call
    :meth:`ValidationResult.check_tested` to refuse them. ``progress`` shows a bar over the
    grasps (stderr).

    Raises:
        ConfigError: the gripper is unknown or has no MuJoCo model, or the grip force is outside
            its range.
        FrameMismatchError: ``grasps`` are not in the object frame.
    """
    cfg = config or ValidationConfig()
    start = time.perf_counter()
    gripper = get_gripper(cfg.gripper)
    if gripper.link_length <= 0.0:
        raise ConfigError(
            f"physics validation simulates linkage grippers only (rg6); got {cfg.gripper!r}"
        )
    if not gripper.min_force <= cfg.grip_force <= gripper.max_force:
        raise ConfigError(
            f"ValidationConfig.grip_force = {cfg.grip_force} N is outside the {gripper.name} "
            f"range [{gripper.min_force}, {gripper.max_force}] N"
        )
    if grasps.frame != "object":
        from mobigrasp.errors import FrameMismatchError

        raise FrameMismatchError(
            f"grasps to validate must be in the object frame, these are in {grasps.frame!r}"
        )
    if grasps.gripper != gripper.name:
        raise ConfigError(
            f"grasps are for gripper {grasps.gripper!r}, the validation simulates "
            f"{gripper.name!r}; set ValidationConfig.gripper"
        )
    n = len(grasps)
    success = np.full(n, np.nan)  # untested until a trial reaches a physical outcome
    reasons = [""] * n
    records: list[TrialRecord] = []

    def done(object_reason: str | None) -> ValidationResult:
        return ValidationResult(
            model.name,
            gripper.name,
            grasps.with_sim_success(success),
            tuple(reasons),
            tuple(records),
            object_reason,
            time.perf_counter() - start,
        )

    if n == 0:
        return done(None)
    mu = float(model.physical.friction[0])
    shortfall = payload_shortfall(model.physical.mass, mu, cfg.grip_force)
    heavy = None
    if shortfall is not None:
        heavy = f"too heavy: {shortfall} (mu {mu:g}, F {cfg.grip_force:g} N, the grip force)"
        if cfg.skip_infeasible:
            reasons[:] = [heavy] * n
            return done(heavy)
    w = grasps.widths
    bad = ~np.isfinite(w) | (w < 0.0)
    wide = ~bad & (w > gripper.max_width + 1e-9)
    for i in np.nonzero(bad)[0]:
        reasons[i] = f"invalid width {w[i]} m (must be a finite opening >= 0)"
    for i in np.nonzero(wide)[0]:
        reasons[i] = f"wider than the stroke: {w[i]:.3f} m > {gripper.max_width} m"
    wide |= bad
    if np.all(wide):
        return done(
            heavy or ("no grasp has a usable width" if np.any(bad) else "wider than the stroke")
        )
    try:
        scene = build_grasp_scene(model, gripper, grip_force=cfg.grip_force, contact=cfg.contact)
    except SimulationError as e:
        reasons[:] = [r or str(e) for r in reasons]
        return done(str(e))
    trial = _Trial(scene, cfg)
    from tqdm import tqdm

    todo = np.nonzero(~wide)[0]
    for i in tqdm(todo, desc=model.name, unit="grasp", disable=not progress, leave=False):
        mine = []
        for k in range(cfg.trials):
            offset, rotvec, scale = _perturbation(cfg, seed, int(i), k)
            dT = np.eye(4)
            dT[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
            dT[:3, 3] = offset
            # the object sits at T_world_object @ dT while the hand aims at T_world_object
            T_world_grasp = scene.T_world_object @ np.linalg.inv(dT) @ grasps.poses[i]
            scene.set_friction_scale(scale)
            mujoco.mj_resetData(scene.model, trial.d)
            trial.t = 0.0
            ok, why, slip, width = trial.run(T_world_grasp, float(grasps.widths[i]))
            mine.append(
                TrialRecord(
                    int(i),
                    k,
                    ok,
                    why,
                    tuple(offset.tolist()),
                    tuple(rotvec.tolist()),  # type: ignore[arg-type]
                    scale,
                    slip,
                    width,
                    round(trial.t, 6),
                )
            )
        scene.set_friction_scale(1.0)
        records.extend(mine)
        outcomes = [r.success for r in mine if r.reason != UNSTABLE]
        success[i] = np.mean(outcomes) if outcomes else np.nan
        reasons[i] = _summarise(mine)
    return done(heavy)


def _validate_job(
    model: ObjectModel, grasps: GraspSet, config: ValidationConfig, seed: int
) -> ValidationResult:
    return validate_grasps(model, grasps, config, seed=seed)


def validate_many(
    items: Sequence[tuple[ObjectModel, GraspSet]],
    config: ValidationConfig | None = None,
    *,
    seed: int = 0,
    backend: Backend = "local",
    workers: int | None = None,
    progress: bool = True,
) -> list[ValidationResult]:
    """:func:`validate_grasps` over objects in parallel (``local`` processes or ``ray``).

    Every object uses the same ``seed``; results come back in the order of ``items`` and do
    not depend on the backend.
    """
    cfg = config or ValidationConfig()
    for m, g in items:
        if not isinstance(m, ObjectModel) or not isinstance(g, GraspSet):
            raise GraspError("validate_many takes (ObjectModel, GraspSet) pairs")
    jobs = [(m, g, cfg, seed) for m, g in items]
    return run_jobs(
        _validate_job, jobs, backend=backend, workers=workers, desc="validate", progress=progress
    )
