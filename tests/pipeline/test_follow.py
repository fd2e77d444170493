"""Trajectories are played from where the arm really is (re-synced slowly when it is off)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mobigrasp.pipeline.execute import follow


class _Arm:
    def __init__(self, q: np.ndarray) -> None:
        self.q = q
        self.calls: list[tuple[np.ndarray, np.ndarray]] = []

    def state(self) -> SimpleNamespace:
        return SimpleNamespace(q=self.q)

    def execute_trajectory(self, times: object, q: object) -> None:
        t, qq = np.asarray(times, float), np.asarray(q, float)
        assert np.allclose(qq[0], self.q, atol=1e-12), "a trajectory must start at the arm"
        self.calls.append((t, qq))
        self.q = qq[-1]


def test_follow_resyncs_slowly_then_plays_the_plan() -> None:
    plan_q = np.array([[0.0, -1.0, 1.0, 0.0, 0.5, 0.0], [0.1, -1.1, 1.2, 0.0, 0.5, 0.0]])
    arm = _Arm(plan_q[0] + np.array([0.0, 0.0, 0.065, 0.0, 0.0, 0.0]))  # elbow pushed off
    follow(arm, [0.0, 1.0], plan_q)
    assert len(arm.calls) == 2
    t, q = arm.calls[0]
    speed = np.max(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None])
    assert speed <= 0.25 + 1e-12
    np.testing.assert_allclose(arm.q, plan_q[-1])


def test_follow_slows_down_by_the_speed_scale() -> None:
    plan_q = np.zeros((2, 6))
    arm = _Arm(plan_q[0].copy())
    follow(arm, [0.0, 1.0], plan_q, speed_scale=0.25)
    np.testing.assert_allclose(arm.calls[0][0], [0.0, 4.0])


def test_follow_plays_directly_when_on_the_plan() -> None:
    plan_q = np.zeros((2, 6))
    arm = _Arm(plan_q[0].copy())
    follow(arm, [0.0, 1.0], plan_q)
    assert len(arm.calls) == 1


class _PushedArm(_Arm):
    """An arm that a pressing gripper pushes ``push`` rad off every move's end."""

    def __init__(self, q: np.ndarray, push: np.ndarray) -> None:
        super().__init__(q)
        self.push = push

    def execute_trajectory(self, times: object, q: object) -> None:
        super().execute_trajectory(times, q)
        self.q = self.q + self.push


def test_an_offset_left_after_the_resync_fades_out_over_half_a_second() -> None:
    """A curved object's lift was refused: the fingers, still pressing, left the wrist 6.6 mrad
    off the start the resync had just brought it to (the robot allows 5)."""
    t = np.linspace(0.0, 2.0, 21)
    plan_q = np.zeros((21, 6))
    plan_q[:, 0] = 0.1 * t
    push = np.array([0.0, 0.0, 0.0, 0.0066, 0.0, 0.0])
    arm = _PushedArm(plan_q[0] + 0.02, push)
    follow(arm, t, plan_q)
    assert len(arm.calls) == 2  # the resync, then the plan from where the arm was left
    tt, q = arm.calls[1]
    np.testing.assert_allclose(q[0], plan_q[0] + push)  # starts at the arm
    late = tt >= 0.5
    np.testing.assert_allclose(q[late], plan_q[late])  # then exactly the plan
    assert np.all(np.abs(np.diff(q[:, 3])) <= 0.0066 / 5 + 1e-12)  # faded, not a jump
