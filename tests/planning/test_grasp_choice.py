"""Grasp choice: filters, the two rules, explanations, refusals."""

from __future__ import annotations

import numpy as np
import pytest
from planning_scene import Q_READY, TABLE_TOP, box_grasps

from mobigrasp.config import from_mapping
from mobigrasp.errors import ConfigError, PlanningError
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.planning import (
    GraspChoiceConfig,
    Scene,
    check_configurations,
    choose_grasp,
    explain_lines,
)

CENTRE = np.array([0.8, 0.0, TABLE_TOP + 0.075])


@pytest.fixture()
def grasps() -> GraspSet:
    return box_grasps(CENTRE, 0.15)


def test_cost_rule_chooses_the_cheapest_feasible(model, scene, grasps) -> None:
    choice = choose_grasp(grasps, model, Q_READY, scene)
    recs = {r.index: r for r in choice.records}
    assert recs[choice.index].accepted and choice.records[0].index == choice.index
    # every grasp ranked cheaper was rejected for a stated reason, none is left unchecked
    for r in choice.records:
        if r.cost < choice.cost:
            assert r.stage in ("filter", "ik", "collision", "path"), r
            assert r.reason
        if r.stage == "unchecked":
            assert r.cost >= choice.cost
    # the path is collision-free and continuous, and ends at the chosen grasp
    path = choice.path
    for name, seg in path.segments.items():
        w = choice.width_open if name == "approach" else choice.width
        ok, why = check_configurations(model, seg, w, scene)
        assert ok.all(), (name, why)
    np.testing.assert_allclose(
        model.grasp_frames(path.q_grasp, choice.width_open), grasps.poses[choice.index], atol=1e-9
    )
    t = choice.terms
    assert t["total"] == pytest.approx(t["base"] + t["arm"] + t["quality"] + t["sim"])


def test_grasps_from_below_and_too_wide_are_filtered(model, scene, grasps) -> None:
    choice = choose_grasp(grasps, model, Q_READY, scene)
    below = np.nonzero(grasps.approaches[:, 2] > 0.5)[0]
    assert len(below) == 3
    recs = {r.index: r for r in choice.records}
    for i in below:
        assert recs[i].stage == "filter" and "from below" in recs[i].reason
    wide = GraspSet(
        grasps.poses, np.full(len(grasps), 0.155), grasps.quality, grasps.sim_success, "rg6", "base"
    )
    with pytest.raises(PlanningError, match="stroke"):
        choose_grasp(wide, model, Q_READY, scene)


def test_nan_sim_success_counts_as_unknown(model, scene, grasps) -> None:
    cfg = GraspChoiceConfig(sim_unknown=0.5, w_sim=2.0)
    choice = choose_grasp(grasps, model, Q_READY, scene, config=cfg)
    for r in choice.records:
        if np.isnan(grasps.sim_success[r.index]):
            assert r.terms["sim"] == pytest.approx(1.0)
        else:
            assert r.terms["sim"] == pytest.approx(2.0 * (1 - grasps.sim_success[r.index]))


def test_closest_rule_takes_the_nearest_feasible_centre(model, scene) -> None:
    # grasps at two heights: the closest rule must take a centre nearest the current hand
    g1 = box_grasps(CENTRE, 0.15, n_below=0)
    g2 = box_grasps(CENTRE + np.array([0.05, 0.15, 0.0]), 0.15, n_below=0)
    g = GraspSet(
        np.concatenate([g1.poses, g2.poses]),
        np.concatenate([g1.widths, g2.widths]),
        np.concatenate([g1.quality, g2.quality]),
        np.concatenate([g1.sim_success, g2.sim_success]),
        "rg6",
        "base",
    )
    choice = choose_grasp(g, model, Q_READY, scene, config=GraspChoiceConfig(rule="closest"))
    hand = model.grasp_frames(Q_READY, model.gripper.max_width)[:3, 3]
    d = np.linalg.norm(g.centers - hand, axis=1)
    assert choice.cost == pytest.approx(d[choice.index])
    for r in choice.records:
        if d[r.index] < d[choice.index] - 1e-12:
            assert r.stage in ("filter", "ik", "collision", "path")


def test_obstacle_around_the_best_grasp_moves_the_choice(model, table, grasps) -> None:
    first = choose_grasp(grasps, model, Q_READY, Scene(table=table))
    G = grasps.poses[first.index]
    # a cloud where the chosen grasp's palm would be
    cloud = G[:3, 3] - 0.15 * G[:3, 0] + np.random.default_rng(0).normal(0, 0.005, (50, 3))
    second = choose_grasp(grasps, model, Q_READY, Scene(table=table, obstacles=cloud))
    assert second.index != first.index
    rec = {r.index: r for r in second.records}[first.index]
    assert not rec.accepted and "another object" in rec.reason


def test_no_feasible_grasp_lists_the_reasons(model, scene, grasps) -> None:
    below = grasps.subset(grasps.approaches[:, 2] > 0.5)
    with pytest.raises(PlanningError, match=r"no feasible grasp among 3.*from below"):
        choose_grasp(below, model, Q_READY, scene)
    far = GraspSet(
        grasps.poses + np.array([[0, 0, 0, 3.0]] * 3 + [[0, 0, 0, 0]]),
        grasps.widths,
        grasps.quality,
        grasps.sim_success,
        "rg6",
        "base",
    )
    with pytest.raises(PlanningError, match="unreachable"):
        choose_grasp(far, model, Q_READY, scene)


def test_explain_and_frame_checks(model, scene, grasps) -> None:
    choice = choose_grasp(grasps, model, Q_READY, scene)
    lines = explain_lines(choice.records, top=3)
    assert lines[0].startswith("CHOSEN") and f"#{choice.index}" in lines[0]
    assert all("rejected" in ln for ln in lines[1:])
    ranked_below = [ln for ln in lines[1:] if "[unchecked]" in ln]
    failed = [ln for ln in lines[1:] if "[unchecked]" not in ln]
    assert len(ranked_below) <= 2 and len(failed) <= 3
    # the failed ones say which check refused them
    assert all("ranked below" not in ln for ln in failed)
    as_dicts = [r.to_dict() for r in choice.records]
    assert sum(d["accepted"] for d in as_dicts) == 1
    with pytest.raises(PlanningError, match="frame 'base'"):
        choose_grasp(GraspSet(grasps.poses, grasps.widths, grasps.quality), model, Q_READY, scene)


def test_config_is_checked() -> None:
    with pytest.raises(ConfigError, match="rule"):
        from_mapping(GraspChoiceConfig, {"rule": "random"})
    cfg = from_mapping(GraspChoiceConfig, {"rule": "closest", "cartesian": {"step": 0.02}})
    assert cfg.rule == "closest" and cfg.cartesian.step == 0.02


def test_a_collision_on_the_approach_rejects_at_the_path_stage(model, table, grasps) -> None:
    first = choose_grasp(grasps, model, Q_READY, Scene(table=table))
    G = grasps.poses[first.index]
    # 5 cm behind the flange at the grasp: clear of the hand there (the hand-only check passes)
    # but in the gripper body at the pre-grasp and in the wrist at the grasp
    back = float(model.gripper.tcp_depth(first.width_open)) + 0.05
    point = G[:3, 3] - back * G[:3, 0]
    scene = Scene(table=table, obstacles=point[None])
    second = choose_grasp(grasps, model, Q_READY, scene)
    rec = {r.index: r for r in second.records}[first.index]
    assert rec.stage == "path" and "approach step" in rec.reason and "another object" in rec.reason
    with pytest.raises(PlanningError, match="approach step"):
        choose_grasp(
            grasps.subset([first.index]),
            model,
            Q_READY,
            scene,
            config=GraspChoiceConfig(max_path_checks=1),
        )


def test_a_hand_that_closes_into_the_table_is_refused(model, scene) -> None:
    """Closing, the RG6's fingertips move forward with the flange held: a top-down grasp
    whose open fingertips clear the table by 4 mm goes about 4 mm deeper closed on a 10 cm
    wide object, below the 3 mm clearance. Raised by 5 mm it passes."""
    from planning_scene import grasp_frame

    g = model.gripper
    width = 0.10
    tip = g.pad_length / 2.0
    poses = [
        grasp_frame(
            np.array([0.0, 0.0, -1.0]),
            np.array([0.0, 1.0, 0.0]),
            np.array([0.8, 0.0, TABLE_TOP + tip + 0.004 + lift]),
        )
        for lift in (0.0, 0.005)
    ]
    grasps = GraspSet(
        np.array(poses), np.full(2, width), np.ones(2), np.full(2, np.nan), "rg6", "base"
    )
    shift = float(g.tcp_depth(width) - g.tcp_depth(width + GraspChoiceConfig().width_clearance))
    assert 0.003 < shift < 0.006
    choice = choose_grasp(grasps, model, Q_READY, scene)
    recs = {r.index: r for r in choice.records}
    assert recs[0].stage == "collision" and recs[0].reason.startswith("closed at the grasp")
    assert choice.index == 1
