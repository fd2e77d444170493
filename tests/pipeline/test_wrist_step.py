"""The wrist step: look from the pre-grasp, then grasp.

One thesis-table trial (the bottle, trial 0) runs with the wrist step while the wrist camera's
frames are kept, with the true flange and object poses at the moment each was taken. The
tests then ask :func:`look` what it makes of that view given predictions that are right, off
by a base-pose error, of the wrong object, or of an empty place, and run whole trials with an
error injected into the robot's pose from its tags.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from mobigrasp.experiments import THESIS_ROWS, ExperimentConfig, TrialSpec, run_trial, trial_scene
from mobigrasp.geometry import RigidTransform, rotation_angle
from mobigrasp.objects import ObjectLibrary
from mobigrasp.objects.primitives import thesis_object
from mobigrasp.perception import RGBDFrame
from mobigrasp.perception.frame_source import FrameSourceBase
from mobigrasp.pipeline import load_objects, pipeline_preset, run_grasp
from mobigrasp.pipeline.cell import WristCamera
from mobigrasp.pipeline.wrist import (
    WristRefusal,
    WristStepConfig,
    completeness_gap,
    look,
    planar,
    without_symmetry,
)


def _spec(row: str, trial: int, *, wrist: bool, loc_error=(0.0, 0.0)) -> TrialSpec:
    i, r = next((i, r) for i, r in enumerate(THESIS_ROWS) if r[0] == row)
    return TrialSpec(*r, trial, 1000 * i + trial, "default", wrist, loc_error)


class _Keep(FrameSourceBase):
    """A wrist camera that keeps each frame with the true flange and object poses."""

    def __init__(self, inner, world, target: str) -> None:
        self.inner, self.world, self.target = inner, world, target
        self.shots: list[tuple[RGBDFrame, np.ndarray, np.ndarray]] = []

    def _read(self) -> RGBDFrame:
        f = self.inner.read()
        self.world.camera_pose("wrist")  # the kinematics up to date
        T_wf = self.world.T_world_body("flange").matrix
        T_wo = self.world.T_world_object(self.target).matrix
        self.shots.append((f, T_wf, T_wo))
        return f


@dataclass
class Shot:
    frame: RGBDFrame
    T_world_flange: np.ndarray
    T_flange_object: np.ndarray  # the truth
    T_flange_camera: RigidTransform
    fixed_points_object: np.ndarray  # the fixed camera's points of the object, object frame
    table_top: float
    hand_depth: float
    result: dict


@pytest.fixture(scope="module")
def shot(pipeline_library: Path) -> Shot:
    from mobigrasp.sim import SimCell, SimWorld
    from mobigrasp.sim.cell import SimWristCamera, sim_wrist_calibration

    models, grasps = load_objects(ObjectLibrary(pipeline_library))
    spec = _spec("bottle", 0, wrist=True)
    scene, sim_model, T = trial_scene(spec, models["bottle"], ExperimentConfig())
    config = pipeline_preset("default", wrist={"enabled": True})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        world = SimWorld(scene, [sim_model], placements={"bottle": T})
        keep = _Keep(SimWristCamera(world), world, "bottle")
        T_fc = sim_wrist_calibration(world)
        with SimCell(world, wrist=WristCamera(keep, T_fc)) as cell:
            assert cell.observer is not None
            first = cell.read()
            T_cw = cell.T_world_camera.inverse().matrix
            T_ow = np.linalg.inv(cell.observer.T_world_object("bottle").matrix)
            mask = cell.observer.true_masks()["bottle"]
            pts = first.points(mask)
            fixed = (
                pts @ (T_ow @ np.linalg.inv(T_cw))[:3, :3].T + (T_ow @ np.linalg.inv(T_cw))[:3, 3]
            )
            result = run_grasp(cell, "bottle", models, grasps, config)
            top = cell.workspace.table.top_z
    assert len(keep.shots) == 1, "the wrist step takes one frame at the pre-grasp"
    f, T_wf, T_wo = keep.shots[0]
    width_open = result.motion["grasp"]["width_open_m"]
    gripper = result.frames.model.gripper
    w = float(np.clip(width_open, gripper.min_width, gripper.max_width))
    depth = float(np.linalg.inv(gripper.T_grasp_flange(w))[2, 3]) + 0.03
    return Shot(f, T_wf, np.linalg.inv(T_wf) @ T_wo, T_fc, fixed, top, depth, result.to_dict())


def _look(shot: Shot, model, T_pred: np.ndarray, **cfg):
    return look(
        [shot.frame],
        model,
        T_flange_camera=shot.T_flange_camera,
        T_flange_object_pred=T_pred,
        T_world_flange=shot.T_world_flange,
        table_top=shot.table_top,
        hand_depth=shot.hand_depth,
        fixed_points_object=shot.fixed_points_object,
        config=WristStepConfig(enabled=True, **cfg),
    )


def _base_error(shot: Shot, offset: float, yaw_deg: float, heading: float) -> np.ndarray:
    """The truth as a base pose off by ``offset`` [m] along ``heading`` and ``yaw_deg`` would
    predict it: the object moved level and turned about up, in the world."""
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    E = np.eye(4)
    E[:2, :2] = [[c, -s], [s, c]]
    E[:2, 3] = offset * np.cos(heading), offset * np.sin(heading)
    T_wf = shot.T_world_flange
    return np.linalg.inv(T_wf) @ E @ T_wf @ shot.T_flange_object


def test_the_run_took_the_wrist_step(shot: Shot) -> None:
    w = shot.result["wrist"]
    assert shot.result["status"] == "executed" and shot.result["label"] != "failure"
    assert w is not None and w["fitness"] > 0.8 and w["points"] > 1000
    assert w["error_after_mm"] < 3.0, str(w)  # the truth, from the simulator
    names = [s["stage"] for s in shot.result["stages"]]
    order = ("transfer", "wrist frame", "wrist look", "approach")
    assert [names.index(n) for n in order] == sorted(names.index(n) for n in order)


@pytest.mark.parametrize("offset, yaw", [(0.02, 0.0), (0.02, 2.0), (0.04, 4.0)])
def test_a_base_pose_error_is_measured_back(shot: Shot, offset: float, yaw: float) -> None:
    model = thesis_object("bottle")
    T_pred = _base_error(shot, offset, yaw, heading=2.0)
    c = np.append(model.bounds.mean(axis=0), 1.0)  # the centre: the same in every equivalent
    truth = shot.T_flange_object @ c
    before = np.linalg.norm((T_pred @ c - truth)[:3])
    seen = _look(shot, model, T_pred)
    after = np.linalg.norm((seen.T_flange_object.matrix @ c - truth)[:3])
    assert before > offset - 1e-6
    assert after < 0.003, (before, after)
    # the bottle's axis stays up; its spin about the axis is no correction
    axis = seen.T_flange_object.matrix[:3, 2]
    assert np.degrees(np.arccos(np.clip(abs(axis @ shot.T_flange_object[:3, 2]), -1, 1))) < 1.0


def test_fusing_the_views_completes_the_cloud(shot: Shot) -> None:
    model = thesis_object("bottle")
    seen = _look(shot, model, shot.T_flange_object)
    gap_fixed = completeness_gap(model, shot.fixed_points_object, 0.005)
    assert seen.gap_fixed == pytest.approx(gap_fixed)
    # measured: 59 % of the bottle's surface unseen by the fixed camera, 47 % with the wrist
    assert seen.gap_completed < seen.gap_fixed - 0.08, (seen.gap_fixed, seen.gap_completed)


def test_an_empty_place_stops_the_grasp(shot: Shot) -> None:
    T_pred = _base_error(shot, 0.35, 0.0, heading=0.0)  # 35 cm beside the bottle: bare table
    with pytest.raises(WristRefusal, match=r"sees no bottle where the fixed camera put it"):
        _look(shot, thesis_object("bottle"), T_pred)


def test_the_wrong_object_stops_the_grasp(shot: Shot) -> None:
    carton = thesis_object("carton")  # asked to grasp a carton where the bottle stands
    with pytest.raises(WristRefusal, match=r"does not show carton|disagree on carton"):
        _look(shot, carton, shot.T_flange_object)


def test_a_disagreement_beyond_the_limit_stops_the_grasp(shot: Shot) -> None:
    T_pred = _base_error(shot, 0.03, 0.0, heading=1.0)
    with pytest.raises(WristRefusal, match=r"disagree on bottle by 3\d mm .*max 20 mm"):
        _look(shot, thesis_object("bottle"), T_pred, max_correction=0.02)


def test_symmetry_and_the_table_shape_the_correction() -> None:
    from scipy.spatial.transform import Rotation

    bottle = thesis_object("bottle")  # continuous about z
    C = np.eye(4)
    C[:3, :3] = Rotation.from_rotvec([0.0, 0.0, 1.2]).as_matrix()  # a pure spin
    C[:3, 3] = [0.01, 0.0, 0.0]
    out = without_symmetry(C, bottle)
    assert np.degrees(rotation_angle(out[:3, :3])) < 1e-6
    np.testing.assert_allclose(out[:3, 3], [0.01, 0.0, 0.0], atol=1e-9)
    box = thesis_object("medicine_box")
    assert box.symmetry.kind == "discrete"
    C = np.eye(4)
    C[:3, :3] = Rotation.from_rotvec([0.0, 0.0, np.pi - 0.02]).as_matrix()  # a half turn, nearly
    assert np.degrees(rotation_angle(without_symmetry(C, box)[:3, :3])) == pytest.approx(
        np.degrees(0.02), abs=1e-6
    )
    # level: a tilt and a vertical shift are dropped, a level shift and a turn about up kept
    T_pred = np.eye(4)
    T_pred[:3, 3] = [0.0, 0.0, 0.3]
    C = np.eye(4)
    C[:3, :3] = Rotation.from_rotvec([0.05, 0.0, 0.1]).as_matrix()
    C[:3, 3] = [0.02, 0.01, 0.03]
    up = np.array([0.0, 1.0, 0.0])  # the world's up, in this flange frame
    D = T_pred @ planar(C, T_pred, up) @ np.linalg.inv(T_pred)
    axis = Rotation.from_matrix(D[:3, :3]).as_rotvec()
    assert abs(axis @ [1.0, 0.0, 0.0]) < 1e-9 and abs(axis @ [0.0, 0.0, 1.0]) < 1e-9
    moved = D[:3, :3] @ T_pred[:3, 3] + D[:3, 3] - T_pred[:3, 3]
    assert abs(moved @ up) < 1e-9


def test_an_injected_localisation_error_is_corrected(pipeline_library: Path) -> None:
    """2 cm / 2 deg added to every base pose from the tags: without the wrist step the
    medicine box is missed or knocked about (held 1 cm off and turned 14 deg), with it the
    grasp is smooth."""
    exp = ExperimentConfig()
    runs = {
        w: run_trial(
            _spec("medicine_box", 1, wrist=w, loc_error=(0.02, 2.0)), str(pipeline_library), exp
        )
        for w in (False, True)
    }
    assert runs[False]["label"] != "smooth", runs[False]["reason"]
    assert runs[True]["label"] == "smooth", runs[True]["reason"]
    w = runs[True]["wrist"]
    assert w["error_before_mm"] > 20 and w["error_after_mm"] < 5 and w["correction_mm"] > 20


def test_the_wrist_step_needs_a_wrist_camera(pipeline_library: Path) -> None:
    from mobigrasp.sim import SimCell, SimWorld

    models, grasps = load_objects(ObjectLibrary(pipeline_library))
    spec = _spec("bottle", 0, wrist=True)
    scene, sim_model, T = trial_scene(spec, models["bottle"], ExperimentConfig())
    scene = dataclasses.replace(scene, settle_time=0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        world = SimWorld(scene, [sim_model], placements={"bottle": T})
        with SimCell(world, wrist=False) as cell:
            q0 = cell.robot.state().q
            r = run_grasp(
                cell, "bottle", models, grasps, pipeline_preset("default", wrist={"enabled": True})
            )
            assert np.abs(cell.robot.state().q - q0).max() < 1e-3  # nothing moved
    assert r.status == "stopped" and "no wrist camera" in r.reason
