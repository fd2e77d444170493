"""The safety envelope refuses, before anything moves, every command that breaks a limit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mobigrasp.errors import PlanningError, SafetyError
from mobigrasp.planning import Box, dora_planning_model
from mobigrasp.planning.guard import GuardedRobot
from mobigrasp.planning.safety import SafetyEnvelope
from mobigrasp.robot import DoraSpec, RobotState

SPEC = DoraSpec()
MODEL = dora_planning_model(SPEC)
Q0 = np.array(SPEC.q_ready)
# a table 0.74 m high whose near edge is 0.7 m ahead of the base (world = base here)
TABLE = Box.table((1.1, 0.0), (0.8, 1.2), 0.74, frame="world")


def _state(q=Q0, xy=(0.0, 0.0), yaw=0.0, width=0.1) -> RobotState:
    return RobotState(0.0, np.array(xy), yaw, (0.0, 0.0), np.asarray(q), np.zeros(6), width, False)


def _envelope() -> SafetyEnvelope:
    return SafetyEnvelope(MODEL, SPEC.arm, (TABLE,))


def _smooth(q0, q1, duration, n=50):
    """A rest-to-rest joint move (cosine profile), times (n,), q (n, 6)."""
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n))
    return np.linspace(0.0, duration, n), q0 + s[:, None] * (np.asarray(q1) - q0)


def _into_table():
    """Joints that put the hand 0.5 m high, 0.9 m ahead: inside the table."""
    q1 = Q0.copy()
    q1[0], q1[1], q1[2] = 0.0, Q0[1] - 1.0, Q0[2] + 0.75
    return q1


def test_a_smooth_move_in_free_space_passes() -> None:
    t, q = _smooth(Q0, Q0 + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.3]), 2.0)
    _envelope().check_trajectory(t, q, _state())


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ("limits", "outside its limits"),
        ("speed", "move at"),
        ("accel", "accelerate at"),
        ("start", "starts"),
        ("table", "table"),
        ("shape", "T >= 2"),
        ("nan", "non-finite"),
        ("times", "increase strictly"),
    ],
)
def test_each_broken_limit_is_refused(case: str, match: str) -> None:
    env = _envelope()
    t, q = _smooth(Q0, Q0 + np.array([0.3, 0, 0, 0, 0, 0]), 2.0)
    if case == "limits":
        t, q = _smooth(Q0, Q0 + np.array([0, 0, -3.0, 0, 0, 0]), 20.0)  # the elbow past -pi
    elif case == "speed":
        t, q = _smooth(Q0, Q0 + np.array([1.5, 0, 0, 0, 0, 0]), 0.5)
    elif case == "accel":  # from rest to 2 rad/s (below the speed limit) in 10 ms
        t = np.array([0.0, 0.01, 0.5])
        q = np.vstack(
            [Q0, Q0 + np.array([0.02, 0, 0, 0, 0, 0]), Q0 + np.array([0.98, 0, 0, 0, 0, 0])]
        )
    elif case == "start":
        q = q + np.array([0.05, 0, 0, 0, 0, 0])
    elif case == "table":
        t, q = _smooth(Q0, _into_table(), 8.0)
    elif case == "shape":
        t, q = t[:1], q[:1]
    elif case == "nan":
        q = q.copy()
        q[3, 2] = np.nan
    elif case == "times":
        t = t[::-1].copy()
    with pytest.raises(SafetyError, match=match):
        env.check_trajectory(t, q, _state())


def test_gripper_force_and_width_refused_not_clipped() -> None:
    env = _envelope()
    env.check_gripper(0.05, 40.0)
    for w, f in ((0.05, 5.0), (0.05, 500.0), (0.5, 40.0), (-0.01, 40.0), (0.05, float("nan"))):
        with pytest.raises(SafetyError, match="refused"):
            env.check_gripper(w, f)


def test_base_into_the_table_refused() -> None:
    env = _envelope()
    env.check_drive(0.2, 0.0, 1.0, _state(xy=(-1.0, 0.0)))  # 0.2 m, far from the table
    with pytest.raises(SafetyError, match="base"):
        env.check_drive(0.5, 0.0, 3.0, _state(xy=(-0.5, 0.0)))  # would run into it
    with pytest.raises(SafetyError, match="limits"):
        env.check_drive(5.0, 0.0, 0.1, _state(xy=(-1.0, 0.0)))
    with pytest.raises(SafetyError, match="goal"):
        env.check_base_goal(0.8, 0.0, 0.0)
    env.check_base_goal(-0.5, 0.0, 0.0)


class _Recorder:
    """A robot that records what reaches it."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def state(self) -> RobotState:
        return _state()

    def execute_trajectory(self, times, q) -> RobotState:
        self.calls.append("trajectory")
        return _state()

    def set_gripper(self, width, force=40.0) -> RobotState:
        self.calls.append("gripper")
        return _state()

    def drive(self, v, omega, duration) -> RobotState:
        self.calls.append("drive")
        return _state()

    def go_to_pose(self, x, y, yaw, *, tolerance=(0.01, 0.02), timeout=60.0) -> RobotState:
        self.calls.append("go_to_pose")
        return _state()


def test_guard_passes_nothing_it_refuses_and_scales_speed() -> None:
    inner = _Recorder()
    guard = GuardedRobot(inner, _envelope(), speed_scale=0.25)
    with pytest.raises(SafetyError):
        guard.execute_trajectory(*_smooth(Q0, _into_table(), 8.0))
    with pytest.raises(SafetyError):
        guard.set_gripper(0.05, 200.0)
    with pytest.raises(PlanningError):  # SafetyError is a PlanningError
        guard.go_to_pose(0.9, 0.0, 0.0)
    assert inner.calls == []
    assert guard.counters.refused == {"trajectory": 1, "gripper": 1, "base": 1}
    # 1.5 rad in 1 s is above the shoulder's 2.1 rad/s peak; at 25 % it plays in 4 s and passes
    t, q = _smooth(Q0, Q0 + np.array([1.5, 0, 0, 0, 0, 0]), 1.0)
    guard.execute_trajectory(t, q)
    assert inner.calls == ["trajectory"]


def test_step_mode_asks_before_each_motion() -> None:
    asked: list[str] = []
    inner = _Recorder()
    guard = GuardedRobot(inner, _envelope(), confirm=lambda what: asked.append(what) or False)
    with pytest.raises(SafetyError, match="operator"):
        guard.set_gripper(0.05, 40.0)
    assert inner.calls == [] and asked and "gripper" in asked[0]


def _capsule_clearance(q_dense: np.ndarray, box: Box) -> float:
    """Smallest distance [m] from any arm capsule's surface to ``box`` (negative: inside),
    from points along links 2..6, independently of the envelope's own check."""
    P = MODEL.link_points(q_dense)  # (N, 7, 3), base = world here
    s = np.linspace(0.0, 1.0, 25)
    p0, p1 = P[:, 1:6], P[:, 2:7]
    pts = p0[..., None, :] + s[:, None] * (p1 - p0)[..., None, :]  # (N, 5, 25, 3)
    d = box.distance(pts) - np.asarray(MODEL.link_radius[1:])[None, :, None]
    return float(d.min())


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dq=st.lists(st.floats(-1.2, 1.2), min_size=6, max_size=6),
    mid=st.lists(st.floats(-0.8, 0.8), min_size=6, max_size=6),
)
def test_nothing_accepted_enters_the_table(dq: list[float], mid: list[float]) -> None:
    """Random three-waypoint paths from the ready pose, timed slowly: every path the envelope
    accepts keeps every arm capsule out of the table, checked 20x denser than it checks."""
    env = _envelope()
    q1 = Q0 + np.asarray(mid)
    q2 = Q0 + np.asarray(dq)
    path = np.vstack([Q0, q1, q2])
    t1, a = _smooth(path[0], path[1], 6.0, 40)
    t2, b = _smooth(path[1], path[2], 6.0, 40)
    t, q = np.concatenate([t1, 6.0 + t2[1:]]), np.vstack([a, b[1:]])
    try:
        env.check_trajectory(t, q, _state())
    except SafetyError:
        return
    fine = np.concatenate(
        [np.linspace(q[k], q[k + 1], 20, endpoint=False) for k in range(len(q) - 1)]
    )
    assert _capsule_clearance(fine, TABLE) >= 0.0


def test_the_simulated_robot_behind_the_guard_refuses_and_does_not_move() -> None:
    """A trajectory into the table through GuardedRobot(SimRobot): refused, and the simulated
    arm has not moved nor has simulation time passed."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from mobigrasp.sim import SceneConfig, SimWorld

    with SimWorld(SceneConfig(seed=0, objects=(), settle_time=0.0)) as world:
        robot = world.robot
        st = robot.state()
        T_base_world = st.T_odom_base.inverse().matrix
        table = world.config.table
        box = Box.table(table.center, table.size, table.height, frame="world")
        env = SafetyEnvelope(MODEL, SPEC.arm, (box,))
        guard = GuardedRobot(robot, env)
        # reach from the ready pose 0.9 m ahead at 0.5 m high, in the robot's own frame
        q_into = _into_table()
        p = MODEL.grasp_frames(q_into, 0.1)[:3, 3]
        assert box.moved(T_base_world, "base").distance(p[None])[0] == 0.0  # inside the table
        t, q = _smooth(np.asarray(st.q), q_into, 8.0)
        t0 = world.time
        with pytest.raises(SafetyError, match="table"):
            guard.execute_trajectory(t, q)
        assert world.time == t0
        np.testing.assert_allclose(robot.state().q, st.q)
        with pytest.raises(SafetyError, match="force"):
            guard.set_gripper(0.05, 500.0)


def _hand_at(lowest: float, q_seed: np.ndarray, width: float = 0.06) -> np.ndarray:
    """Joints that hold the hand straight down over the table, its lowest point ``lowest`` [m]
    above the table top."""
    from mobigrasp.grasping.hand_boxes import hand_lowest

    G = np.eye(4)
    G[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]  # approach straight down
    G[:3, 3] = [0.95, 0.0, 1.0]
    G[2, 3] += 0.74 + lowest - hand_lowest(MODEL.gripper, G[None], np.array([width]))[0]
    q = MODEL.kin.ik_closest(MODEL.flange_targets(G[None], np.array([width]))[0], q_seed)
    assert np.allclose(MODEL.grasp_frames(q[None], np.array([width]))[0], G, atol=1e-6)
    return q


def test_a_lift_out_of_the_tables_clearance_band_passes_and_nothing_deeper() -> None:
    """A hand that closed 1 mm over the table (inside the 2 mm band: an arm pressed down by
    the fingers) may be lifted out of it; a move that starts there and goes lower, or one that
    enters the band from clear of it, is refused."""
    env = _envelope()
    q_low = _hand_at(0.001, Q0)
    q_up = _hand_at(0.05, q_low)
    q_lower = _hand_at(0.0005, q_low)
    width = 0.06
    t, q = _smooth(q_low, q_up, 2.0)
    env.check_trajectory(t, q, _state(q_low, width=width))  # out of the band: passes
    with pytest.raises(SafetyError, match="below the table top"):
        env.check_trajectory(*_smooth(q_up, q_low, 2.0), _state(q_up, width=width))
    with pytest.raises(SafetyError, match="below the table top"):
        env.check_trajectory(*_smooth(q_low, q_lower, 2.0), _state(q_low, width=width))
