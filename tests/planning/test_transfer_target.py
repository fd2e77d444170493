"""The arm's transfer to the pre-grasp goes around the object it is about to grasp.

Trial 2013 of the thesis table: the direct joint move to a carton's pre-grasp swept the
gripper's bracket through the carton and knocked it over before the approach began, because
the transfer was checked against the table and the other objects only.
"""

from __future__ import annotations

import numpy as np
from planning_scene import Q_READY, TABLE_TOP, grasp_frame

from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.planning import Box, Scene, check_configurations, plan_motion

CENTRE = np.array([0.8, 0.0, TABLE_TOP + 0.075])


def _box_surface(size: float = 0.06, height: float = 0.15, step: float = 0.01) -> np.ndarray:
    """(M, 3) [m] points on the surface of a box standing at CENTRE's foot, world frame."""
    h = size / 2
    g = np.mgrid[-h : h + 1e-9 : step, -h : h + 1e-9 : step, 0 : height + 1e-9 : step]
    g = g.reshape(3, -1).T
    on = (np.abs(g[:, 0]) > h - 1e-9) | (np.abs(g[:, 1]) > h - 1e-9)
    on |= (g[:, 2] < 1e-9) | (g[:, 2] > height - 1e-9)
    return g[on] + [CENTRE[0], CENTRE[1], TABLE_TOP]


def _side_frame(angle: float, distance: float) -> np.ndarray:
    """A grasp frame approaching the box horizontally from ``angle`` [rad], ``distance`` [m]
    back from its centre."""
    app = -np.array([np.cos(angle), np.sin(angle), 0.0])
    return grasp_frame(app, np.array([-app[1], app[0], 0.0]), CENTRE - distance * app)


def test_the_transfer_goes_around_the_target(model) -> None:
    table = Box.table((1.0, 0.0), (0.8, 1.2), TABLE_TOP, frame="world")
    target = _box_surface()
    # one grasp from the far (+x) side; the hand starts on the box's other (-y, +x) side
    grasp = GraspSet(_side_frame(np.pi, 0.0)[None], [0.06], [1.0], [1.0], "rg6", "world")
    start = _side_frame(np.radians(135.0), 0.16)
    q0 = model.kin.ik_closest(model.flange_targets(start, 0.08)[0], Q_READY)
    seen = Scene(table=table, obstacles=target, frame="world").moved(np.eye(4), "base")
    assert check_configurations(model, q0, 0.08, seen)[0][0]  # it starts clear of the box

    def transfer_clear(plan) -> tuple[bool, str]:
        """Every transfer sample (up to the pre-grasp) clear of the box and the table."""
        k_app = plan.arm_pieces["approach"]
        k_via = plan.arm_pieces.get("to_via", 0)
        ok0, why0 = check_configurations(model, plan.arm.q[: k_via + 1], 0.08, seen)
        ok1, why1 = check_configurations(
            model, plan.arm.q[k_via : k_app + 1], plan.grasp.width_open, seen
        )
        return bool(ok0.all() and ok1.all()), next((w for w in why0 + why1 if w), "")

    blind = plan_motion(grasp, model, (0.0, 0.0, 0.0), q0, table, width_current=0.08)
    assert next(iter(blind.arm_pieces)) == "to_pregrasp"  # a direct joint move ...
    assert not transfer_clear(blind)[0]  # ... that sweeps the hand through the box
    plan = plan_motion(
        grasp, model, (0.0, 0.0, 0.0), q0, table, width_current=0.08, target_world=target
    )
    assert plan.base_distance == 0.0
    ok, why = transfer_clear(plan)
    assert ok, why
    assert list(plan.arm_pieces)[:3] == ["retract", "to_via", "to_pregrasp"]  # over the top
    # the grasp's own approach, close and lift still reach into the box: the same grasp
    np.testing.assert_allclose(plan.grasp.T_base_grasp, blind.grasp.T_base_grasp, atol=1e-12)
