"""RigidTransform and rotation conversions: group axioms, round trips, frame checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mobigrasp.errors import FrameMismatchError
from mobigrasp.geometry import (
    RigidTransform,
    axis_angle_from_matrix,
    matrix_from_axis_angle,
    matrix_from_quaternion,
    orthonormalize,
    quaternion_from_matrix,
    rotation_angle,
)

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def random_transform(
    rng: np.random.Generator, parent: str = "a", child: str = "b"
) -> RigidTransform:
    R = Rotation.random(random_state=rng).as_matrix()
    return RigidTransform.from_rt(R, rng.normal(size=3), parent, child)


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_inverse_composes_to_identity(seed: int) -> None:
    T = random_transform(np.random.default_rng(seed))
    I_aa = T @ T.inverse()
    I_bb = T.inverse() @ T
    assert (I_aa.parent, I_aa.child) == ("a", "a")
    assert (I_bb.parent, I_bb.child) == ("b", "b")
    np.testing.assert_allclose(I_aa.matrix, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(I_bb.matrix, np.eye(4), atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_composition_is_associative_and_maps_points(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T_ab, T_bc, T_cd = (random_transform(rng, p, c) for p, c in ("ab", "bc", "cd"))
    left = (T_ab @ T_bc) @ T_cd
    right = T_ab @ (T_bc @ T_cd)
    np.testing.assert_allclose(left.matrix, right.matrix, atol=1e-12)
    p_d = rng.normal(size=(7, 3))
    np.testing.assert_allclose(left @ p_d, T_ab @ (T_bc @ (T_cd @ p_d)), atol=1e-12)


def test_mismatched_frames_are_refused() -> None:
    rng = np.random.default_rng(0)
    T_ab = random_transform(rng, "a", "b")
    T_cd = random_transform(rng, "c", "d")
    with pytest.raises(FrameMismatchError, match="'b' does not match 'c'"):
        T_ab @ T_cd


def test_invalid_matrices_are_refused() -> None:
    with pytest.raises(ValueError, match="not a rotation"):
        RigidTransform(np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="non-finite"):
        RigidTransform(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="shape"):
        RigidTransform(np.eye(3))


def test_matrix_is_read_only_and_copied() -> None:
    M = np.eye(4)
    T = RigidTransform(M, "a", "b")
    M[0, 3] = 5.0
    assert T.translation[0] == 0.0
    with pytest.raises(ValueError):
        T.matrix[0, 3] = 1.0


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_quaternion_and_axis_angle_round_trips(seed: int) -> None:
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=rng).as_matrix()
    q = quaternion_from_matrix(R)
    assert q[0] >= 0.0
    np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-12)
    np.testing.assert_allclose(matrix_from_quaternion(q), R, atol=1e-10)
    np.testing.assert_allclose(matrix_from_axis_angle(axis_angle_from_matrix(R)), R, atol=1e-10)


def test_quaternion_is_w_first() -> None:
    # 90 deg about z: (w, x, y, z) = (cos 45, 0, 0, sin 45)
    R = matrix_from_axis_angle([0.0, 0.0, np.pi / 2])
    np.testing.assert_allclose(quaternion_from_matrix(R), [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])
    T = RigidTransform.from_quaternion([np.sqrt(0.5), 0, 0, np.sqrt(0.5)], [1, 2, 3])
    np.testing.assert_allclose(T @ np.array([1.0, 0.0, 0.0]), [1.0, 3.0, 3.0], atol=1e-12)


def test_orthonormalize_projects_noise_away() -> None:
    rng = np.random.default_rng(3)
    R = Rotation.random(random_state=rng).as_matrix()
    R_noisy = R + 1e-3 * rng.normal(size=(3, 3))
    R_fixed = orthonormalize(R_noisy)
    np.testing.assert_allclose(R_fixed.T @ R_fixed, np.eye(3), atol=1e-12)
    assert rotation_angle(R_fixed.T @ R) < 5e-3


def test_distance_to() -> None:
    A = RigidTransform.identity("w", "o")
    B = RigidTransform.from_axis_angle([0, 0, 0.3], [0.1, 0, 0], "w", "o")
    d, ang = A.distance_to(B)
    assert d == pytest.approx(0.1)
    assert ang == pytest.approx(0.3)
