"""UR10 kinematics: FK against robot.specs, Jacobian against finite differences, IK round trips."""

from __future__ import annotations

import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis.extra.numpy import arrays

from mobigrasp.errors import PlanningError
from mobigrasp.planning import ur10_kinematics, wrap_to_pi
from mobigrasp.robot.specs import UR10Spec, ur10_fk, ur10_link_frames

KIN = ur10_kinematics()


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.uniform(KIN.q_min, KIN.q_max, size=(n, 6))
    return q


def test_fk_matches_robot_specs() -> None:
    rng = np.random.default_rng(0)
    for q in _random_q(rng, 20):
        np.testing.assert_allclose(KIN.fk(q), ur10_fk(q), atol=1e-12)
        np.testing.assert_allclose(KIN.link_frames(q)[1:], ur10_link_frames(q), atol=1e-12)


def test_fk_home_pose_is_the_stretched_arm() -> None:
    # q = 0: the arm stretched along -x of the base at shoulder height, flange pointing down... the
    # published zero pose of the UR: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
    s = UR10Spec()
    T = KIN.fk(np.zeros(6))
    np.testing.assert_allclose(
        T[:3, 3], [s.a[1] + s.a[2], -(s.d[3] + s.d[5]), s.d[0] - s.d[4]], atol=1e-12
    )


def test_fk_batches_like_single_calls() -> None:
    rng = np.random.default_rng(1)
    Q = _random_q(rng, 7).reshape(7, 6)
    np.testing.assert_allclose(KIN.fk(Q), np.array([KIN.fk(q) for q in Q]), atol=1e-14)


@pytest.mark.parametrize("point", [None, (0.0, 0.0, 0.2)])
def test_jacobian_matches_finite_differences(point: tuple[float, float, float] | None) -> None:
    rng = np.random.default_rng(2)
    h = 1e-6
    off = np.zeros(3) if point is None else np.asarray(point)
    for q in _random_q(rng, 10):
        J = KIN.jacobian(q, point)
        T0 = KIN.fk(q)
        Jn = np.zeros((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = h
            Tp, Tm = KIN.fk(q + dq), KIN.fk(q - dq)
            pp = Tp[:3, :3] @ off + Tp[:3, 3]
            pm = Tm[:3, :3] @ off + Tm[:3, 3]
            Jn[:3, j] = (pp - pm) / (2 * h)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T  # skew(omega)
            Jn[3:, j] = [dR[2, 1], dR[0, 2], dR[1, 0]]
        np.testing.assert_allclose(J, Jn, atol=1e-7)


def test_ik_round_trip_every_solution() -> None:
    rng = np.random.default_rng(3)
    for q in _random_q(rng, 200):
        T = KIN.fk(q)
        sols = KIN.ik(T)
        assert len(sols) > 0
        assert np.all(KIN.within_limits(sols))
        err = np.abs(KIN.fk(sols) - T).max()
        assert err < 1e-9, err
        # the configuration FK came from is in the set (up to 2 pi wraps)
        d = np.abs(wrap_to_pi(sols - q)).max(axis=1)
        assert d.min() < 1e-7
        # and exactly (not only up to wraps), since every wrap within the limits is returned
        assert np.abs(sols - q).max(axis=1).min() < 1e-7


def test_ik_generic_pose_has_eight_branches_and_wraps() -> None:
    q = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    T = KIN.fk(q)
    Q, valid = KIN.ik_branches(T)
    assert valid.sum() == 8
    branches = Q[0]
    # eight distinct configurations
    assert len(np.unique(np.round(branches, 6), axis=0)) == 8
    sols = KIN.ik(T)
    # five joints with +-2 pi limits: every branch has 2^5 copies inside the limits
    assert len(sols) == 8 * 32
    assert len(KIN.ik(T, all_wraps=False)) == 8


def test_ik_closest_returns_the_seed_branch() -> None:
    rng = np.random.default_rng(4)
    n = 0
    for q in _random_q(rng, 80):
        T = KIN.fk(q)
        seed = q + rng.normal(0, 0.02, 6)
        got = KIN.ik_closest(T, seed)
        # by definition: the nearest of all solutions
        sols = KIN.ik(T)
        assert np.linalg.norm(got - seed) <= np.linalg.norm(sols - seed, axis=1).min() + 1e-9
        # away from the elbow and wrist singularities that is the branch the seed came from
        if abs(np.sin(q[2])) > 0.2 and abs(np.sin(q[4])) > 0.2:
            np.testing.assert_allclose(got, q, atol=1e-7)
            n += 1
    assert n > 30


def test_ik_wrist_singularity_keeps_seed_q6() -> None:
    q = np.array([0.4, -1.0, 1.2, -0.5, 0.0, 0.7])  # q5 = 0: wrist singular
    T = KIN.fk(q)
    got = KIN.ik_closest(T, q)
    np.testing.assert_allclose(KIN.fk(got), T, atol=1e-9)


def test_ik_unreachable_is_empty_with_reason() -> None:
    T = np.eye(4)
    T[:3, 3] = [2.5, 0.0, 0.5]
    assert KIN.ik(T).shape == (0, 6)
    with pytest.raises(PlanningError, match="beyond the arm's reach"):
        KIN.ik_closest(T, np.zeros(6))
    T[:3, 3] = [0.0, 0.0, 0.5]  # wrist centre on the base axis
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    with pytest.raises(PlanningError, match="shoulder-offset"):
        KIN.ik_closest(T, np.zeros(6))


def test_ik_closest_refuses_a_jump() -> None:
    q = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    T = KIN.fk(q)
    far_seed = q.copy()
    far_seed[2] = -1.4  # the other elbow branch is the nearest ... but still far
    with pytest.raises(PlanningError, match="branch flip"):
        KIN.ik_closest(T, q + np.array([0, 0, 0, 0, 0, 1.0]), max_joint_step=0.5)
    got = KIN.ik_closest(T, far_seed)
    np.testing.assert_allclose(KIN.fk(got), T, atol=1e-9)


def test_bad_input_refused() -> None:
    with pytest.raises(PlanningError):
        KIN.fk(np.zeros(5))
    with pytest.raises(PlanningError):
        KIN.ik(np.eye(3))


@settings(max_examples=150, deadline=None)
@example(np.array([0.0, 0.0, 0.0, -1.125, 0.0, 0.0]))  # stretched elbow, wrist singular
@example(np.array([1e-5, 1e-5, 0.0, 1e-5, 1e-5, 1e-5]))  # ... and nearly so
@example(np.array([-1e-5, -1e-5, 0.0, -1e-5, -1e-5, -1e-5]))
@example(np.full(6, -1.32376166e-08))  # all at zero up to rounding: stretched and wrist singular
@given(
    arrays(np.float64, 6, elements=st.floats(-np.pi, np.pi, allow_nan=False)),
)
def test_ik_round_trip_property(q: np.ndarray) -> None:
    T = KIN.fk(q)
    sols = KIN.ik(T, q_seed=q, all_wraps=False)
    assert len(sols) >= 1
    assert np.abs(KIN.fk(sols) - T).max() < 1e-9
    # the nearest solution is the configuration itself (up to wraps), except at the elbow and
    # wrist singularities, where q3 (stretched arm) or q4/q6 (q5 = 0) are ill-conditioned
    if abs(np.sin(q[2])) > 1e-3 and abs(np.sin(q[4])) > 1e-3:
        assert np.abs(wrap_to_pi(sols[0] - q)).max() < 1e-6
