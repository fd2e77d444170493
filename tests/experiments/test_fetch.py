"""The fetch experiment: its trial draws, the baseline's stand-off, the summary, the command's
argument errors; in physics (slow), the motion meter, one trial of each variant, and Ray
against the local pool."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mobigrasp.cli.main import main
from mobigrasp.errors import ConfigError
from mobigrasp.experiments.fetch import (
    FetchConfig,
    fetch_trials,
    standoff_pose,
    summarise_fetch,
)

TABLE = (1.6, 0.8)


def _rect_distance(xy: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distance (N,) of points (N, 2) from the axis-aligned rectangle of half sizes ``half``."""
    return np.linalg.norm(np.maximum(np.abs(xy) - half, 0.0), axis=1)


def test_trials_start_1_to_3_m_away_at_any_heading_with_the_target_anywhere() -> None:
    cfg = FetchConfig()
    specs = fetch_trials(400, 3, cfg, ("ours",))
    start = np.array([s.start for s in specs])
    half = np.asarray(TABLE) / 2
    d = _rect_distance(start[:, :2], half)
    assert d.min() >= 1.0 and d.max() <= 3.0
    assert d.min() < 1.05 and d.max() > 2.95  # the whole range is used
    assert np.all(start[:, 1] < -half[1])  # on the near side, in the camera's view
    yaw = start[:, 2]
    assert np.all(np.abs(yaw) <= np.pi)
    counts, _ = np.histogram(yaw, bins=8, range=(-np.pi, np.pi))
    assert counts.min() > 20  # every heading sector, roughly uniform (50 expected)
    xy = np.array([s.target_xy for s in specs])
    inner = half - cfg.target_margin
    assert np.all(np.abs(xy) <= inner + 1e-12)
    assert xy[:, 1].max() > inner[1] - 0.03  # up to the far edge ...
    assert xy[:, 1].min() < -inner[1] + 0.03  # ... and the near one
    assert np.abs(xy[:, 0]).max() > inner[0] - 0.03  # and both ends
    assert {s.target for s in specs} == set(cfg.objects)


def test_trials_are_deterministic_and_shared_by_the_variants() -> None:
    a = fetch_trials(5, 7)
    assert a == fetch_trials(5, 7)
    assert [s.variant for s in a[:2]] == ["ours", "baseline"]
    for k in range(5):
        ours, base = a[2 * k], a[2 * k + 1]
        assert ours.seed == base.seed == 7 * 100_000 + k
        assert (ours.start, ours.target_xy, ours.target_yaw, ours.target) == (
            base.start,
            base.target_xy,
            base.target_yaw,
            base.target,
        )
    b = fetch_trials(5, 8)
    assert all(x.start != y.start for x, y in zip(a[::2], b[::2], strict=True))
    # trial k does not depend on how many trials run
    assert fetch_trials(2, 7)[2] == a[2]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"trials": 0, "seed": 0}, "trials"),
        ({"trials": 1, "seed": -1}, "seed"),
        ({"trials": 1, "seed": 0, "variants": ("ours", "greedy")}, "greedy"),
    ],
)
def test_bad_trial_requests_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        fetch_trials(**kwargs)


def test_bad_configs_are_refused() -> None:
    with pytest.raises(ConfigError, match="start_distance"):
        FetchConfig(start_distance=(3.0, 1.0))
    with pytest.raises(ConfigError):
        FetchConfig(baseline_standoff=0.1)  # the base would stand in the table
    with pytest.raises(ConfigError, match="objects"):
        FetchConfig(objects=())


@pytest.mark.parametrize(
    ("target", "pose"),
    [
        ((0.1, 0.3), (0.1, 0.4 + 0.7, -np.pi / 2)),  # far edge: the base goes round
        ((-0.2, -0.25), (-0.2, -0.4 - 0.7, np.pi / 2)),  # near edge
        ((0.7, 0.0), (0.8 + 0.7, 0.0, np.pi)),  # +x end
        ((-0.75, 0.1), (-0.8 - 0.7, 0.1, 0.0)),  # -x end
    ],
)
def test_standoff_faces_the_nearest_edge_level_with_the_target(target, pose) -> None:
    got = standoff_pose(target, TABLE, 0.7)
    assert np.allclose(got[:2], pose[:2])
    assert abs(np.angle(np.exp(1j * (got[2] - pose[2])))) < 1e-12


def test_standoff_geometry_holds_for_any_target() -> None:
    rng = np.random.default_rng(0)
    half = np.asarray(TABLE) / 2
    centre = np.array([0.3, -0.2])
    for xy in rng.uniform(-half, half, (200, 2)):
        x, y, yaw = standoff_pose(xy + centre, TABLE, 0.7, centre)
        p = np.array([x, y]) - centre
        # 0.7 m outside the table, from the edge the target is nearest to
        assert np.isclose(_rect_distance(p[None], half)[0], 0.7)
        gaps = np.array([half[0] - xy[0], half[0] + xy[0], half[1] - xy[1], half[1] + xy[1]])
        side = np.argmin(gaps)
        assert np.isclose(abs(p[side // 2]), half[side // 2] + 0.7)
        # level with the target along the edge, and facing it across the edge
        assert np.isclose(p[1 - side // 2], xy[1 - side // 2])
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        to_target = (xy - p) / np.linalg.norm(xy - p)
        assert heading @ to_target > 1 - 1e-9


def _record(variant: str, label: str, time_s: float, dist: float, energy: float, **viol: int):
    return {
        "variant": variant,
        "trial": 0,
        "label": label,
        "status": "executed",
        "base_moves_total": 1,
        "measured": {
            "time_s": time_s,
            "base_distance_m": dist,
            "base_rotation_rad": 0.0,
            "energy_J": energy,
            "energy_arm_J": energy / 2,
            "energy_base_J": energy / 2,
        },
        "violations": {"joint_limit_violations": 0, **viol},
        "guard": {"passed": {"base": 1}, "refused": {}},
    }


def test_summary_means_rates_and_violations() -> None:
    recs = [
        _record("ours", "smooth", 10.0, 1.0, 100.0),
        _record("ours", "failure", 20.0, 3.0, 300.0, base_speed_violations=2),
        _record("baseline", "non-smooth", 30.0, 2.0, 50.0),
    ]
    s = summarise_fetch(recs)
    assert set(s) == {"ours", "baseline"}
    o = s["ours"]
    assert o["success_rate"] == 0.5 and o["smooth_rate"] == 0.5
    assert (o["mean_time_s"], o["mean_base_distance_m"], o["mean_energy_J"]) == (15.0, 2.0, 200.0)
    assert o["success_mean_time_s"] == 10.0
    assert o["violations_total"] == 2 and o["violations"]["base_speed_violations"] == 2
    assert s["baseline"]["success_rate"] == 1.0 and s["baseline"]["violations_total"] == 0


# --- the command ------------------------------------------------------------------------------


@pytest.fixture
def no_trials(monkeypatch: pytest.MonkeyPatch) -> None:
    def started(*args: object, **kwargs: object) -> None:
        pytest.fail("a trial started although the arguments are bad")

    monkeypatch.setattr("mobigrasp.parallel.run_jobs", started)
    monkeypatch.setattr("mobigrasp.pipeline.library.ensure_objects", started)


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["--trials", "0"], 2, "must be a positive integer"),
        (["--trials", "many"], 2, "must be a positive integer"),
        (["--seed", "-3"], 2, "non-negative integer"),
        (["--variants", "ours,greedy"], 1, "greedy"),
        (["--variants", "ours,ours"], 1, "given twice"),
        (["--mode", "99x99"], 1, "unknown camera mode"),
        (["--objects", ""], 1, "at least one"),
    ],
)
def test_bad_arguments_exit_with_a_clear_error(no_trials, capsys, tmp_path, argv, code, message):
    full = ["experiment", "fetch", "--out", str(tmp_path / "o"), *argv]
    if code == 2:
        with pytest.raises(SystemExit) as e:
            main(full)
        assert e.value.code == 2
    else:
        assert main(full) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_unknown_object_is_refused_before_any_trial(monkeypatch, capsys, tmp_path):
    def started(*args: object, **kwargs: object) -> None:
        pytest.fail("a trial started although the object is unknown")

    monkeypatch.setattr("mobigrasp.parallel.run_jobs", started)
    rc = main(["experiment", "fetch", "--objects", "teapot", "--library", str(tmp_path), "--json"])
    out, err = capsys.readouterr()
    assert rc == 1 and "teapot" in err and "Traceback" not in err
    assert json.loads(out.strip().splitlines()[-1])["error"] == "LibraryError"


# --- in physics ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fetch_library(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.pipeline import ensure_objects

    root = tmp_path_factory.mktemp("fetch_library")
    ensure_objects(ObjectLibrary(root), ["bottle"], progress=None)
    return root


@pytest.mark.slow
def test_meter_measures_drive_distance_and_arm_work_against_gravity() -> None:
    import mujoco

    from mobigrasp.sim import SceneConfig, SimWorld
    from mobigrasp.sim.meter import MotionMeter

    scene = SceneConfig(objects=(), robot_pose=(0.0, -2.0, 0.0), settle_time=0.0)
    world = SimWorld(scene, [])
    robot = world.robot
    assert robot is not None
    meter = MotionMeter(world)
    robot.go_to_pose(1.0, -2.0, 0.0, tolerance=(0.005, 0.01))
    after_drive = meter.totals.base_distance_m
    assert after_drive == pytest.approx(1.0, abs=0.02)
    # kinetic energy spent at the peak speed at least, with rolling resistance on top
    v_peak = 1.1
    assert meter.totals.energy_base_kinetic_J >= 0.5 * meter.mass * (0.5 * v_peak) ** 2
    assert meter.totals.energy_arm_J < 1.0  # the arm held still
    # lift the arm: the shoulder up by 0.5 rad in 2 s; work >= the potential energy gained
    m, d = world.model, world.data
    link2 = m.body("ur10_link2").id  # what the shoulder moves: links 2-6 and the gripper

    def potential() -> float:
        mujoco.mj_forward(m, d)
        return float(m.body_subtreemass[link2] * 9.81 * d.subtree_com[link2][2])

    # the shoulder down by 0.5 rad in 2 s (from the folded arm any turn lowers it), then back
    # up: raising costs at least the potential energy it gains, lowering gives nothing back
    q0 = robot.q
    q1 = q0.copy()
    q1[1] -= 0.5
    t = np.linspace(0.0, 2.0, 101)
    s = (0.5 - 0.5 * np.cos(np.pi * t / 2.0))[:, None]
    robot.execute_trajectory(t, q0 + s * (q1 - q0))
    pe_low, e_low = potential(), meter.totals.energy_arm_J
    robot.execute_trajectory(t, q1 + s * (q0 - q1))
    gained = potential() - pe_low
    totals = meter.close()
    assert gained > 5.0  # the arm rose
    # joint damping loses some, no motor gets work back: at least the gain, not many times more
    assert gained - 1.0 <= totals.energy_arm_J - e_low < 3.0 * gained + 20.0
    assert totals.base_speed_violations == totals.base_accel_violations == 0
    assert totals.base_lateral_violations == 0
    assert totals.time_s > 2.0
    world.close()


@pytest.mark.slow
def test_one_fetch_trial_of_each_variant_end_to_end(fetch_library, tmp_path, capsys):
    out = tmp_path / "fetch"
    argv = ["experiment", "fetch", "--trials", "1", "--seed", "2", "--objects", "bottle"]
    rc = main([*argv, "--library", str(fetch_library), "--out", str(out), "--json"])
    assert rc == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    data = json.loads((out / "fetch.json").read_text())
    assert printed["summary"] == data["summary"]
    for key in ("ours", "baseline"):
        s = data["summary"][key]
        for f in ("success_rate", "mean_time_s", "mean_base_distance_m", "mean_energy_J"):
            assert s[f] is not None and s[f] >= 0
        assert s["violations_total"] == 0 and s["guard_refused"] == 0
    ours, base = data["trials"]
    assert ours["seed"] == base["seed"] == 200_000 and ours["start"] == base["start"]
    assert data["meta"]["seed"] == 2 and data["meta"]["fetch_config"]["table_size"] == [1.6, 0.8]
    # the baseline drove to its stand-off and re-localised there before grasping
    assert base["standoff_goal"] is not None and base["base_moves_total"] >= 1
    if base["base_moves_total"] == 1:  # no corrective move after the stand-off
        assert np.allclose(base["base_end"][:2], base["standoff_goal"][:2], atol=0.03)
    for t in (ours, base):
        assert t["measured"]["base_distance_m"] > 0.1  # 1-3 m away: both had to drive
        assert t["localization_error_m"] < 0.02
    assert "| ours |" in (out / "fetch.md").read_text()


@pytest.mark.slow
def test_ray_gives_the_same_trials_as_the_local_pool(fetch_library) -> None:
    pytest.importorskip("ray")
    from mobigrasp.experiments.fetch import run_fetch_trial
    from mobigrasp.parallel import run_jobs

    config = FetchConfig(objects=("bottle",))
    jobs = [(s, str(fetch_library), config) for s in fetch_trials(2, 5, config, ("ours",))]
    local = run_jobs(run_fetch_trial, jobs, backend="local", workers=2, progress=False)
    remote = run_jobs(run_fetch_trial, jobs, backend="ray", progress=False)
    for a, b in zip(local, remote, strict=True):
        assert (a["seed"], a["status"], a["label"]) == (b["seed"], b["status"], b["label"])
        assert a["base_moves_total"] == b["base_moves_total"]
        assert (a["start"], a["target_xy"], a["target"]) == (
            b["start"],
            b["target_xy"],
            b["target"],
        )
        # Ray sets OMP_NUM_THREADS=1 in its workers, the pool keeps all threads: sums in another
        # order (the likely cause) move a pose estimate by a rounding error and a motion by a
        # control step or so (a run here: 13.18 s against 13.16 s), never the outcome
        for k in ("time_s", "base_distance_m", "energy_J"):
            assert a["measured"][k] == pytest.approx(b["measured"][k], rel=0.05, abs=0.05)
