"""Pose distances, NMS, voxel averaging, local frames and hand rotations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mobigrasp.config import from_mapping
from mobigrasp.errors import ConfigError, GraspError
from mobigrasp.grasping import (
    GraspConfig,
    grasp_distances,
    hand_rotations,
    local_frames,
    non_maximum_suppression,
    voxel_cloud,
)

FLIP = np.diag([1.0, -1.0, -1.0])  # 180 deg about the approach (x)


def _poses(rng: np.random.Generator, n: int, spread: float = 0.05) -> np.ndarray:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=rng.integers(1 << 31)).as_matrix()
    T[:, :3, 3] = rng.uniform(-spread, spread, (n, 3))
    return T


@given(st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_distance_ignores_the_flip_about_the_approach(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T = _poses(rng, 2)
    flipped = T[1].copy()
    flipped[:3, :3] = T[1, :3, :3] @ FLIP
    dt, dr = grasp_distances(T[0], np.stack([T[1], flipped]))
    assert dt[0] == pytest.approx(dt[1])
    assert dr[0] == pytest.approx(dr[1], abs=1e-7)
    _, d_self = grasp_distances(T[0], (T[0] @ np.diag([1, -1, -1, 1.0]))[None])
    assert d_self[0] < 1e-6


def test_distance_of_a_known_rotation() -> None:
    T = np.eye(4)
    U = np.eye(4)
    U[:3, :3] = Rotation.from_rotvec([0.0, 0.0, 0.3]).as_matrix()  # about z: no flip shortcut
    U[:3, 3] = [0.0, 0.03, 0.04]
    dt, dr = grasp_distances(T, U[None])
    assert dt[0] == pytest.approx(0.05)
    assert dr[0] == pytest.approx(0.3)
    V = np.eye(4)
    V[:3, :3] = Rotation.from_rotvec([math.pi - 0.2, 0.0, 0.0]).as_matrix()  # about x: 0.2
    assert grasp_distances(T, V[None])[1][0] == pytest.approx(0.2)


@given(st.integers(0, 10_000))
@settings(max_examples=20, deadline=None)
def test_nms_keeps_best_first_and_no_close_pairs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T = _poses(rng, 300, spread=0.02)
    s = rng.random(300)
    keep = non_maximum_suppression(T, s, translation=0.01, rotation=0.5)
    assert keep[0] == int(np.argmax(s))
    assert np.all(np.diff(s[keep]) <= 0)
    for i, k in enumerate(keep):
        dt, dr = grasp_distances(T[k], T[keep[i + 1 :]])
        assert not np.any((dt < 0.01) & (dr < 0.5))
    # every dropped grasp is close to a kept one that scores at least as well
    dropped = np.setdiff1d(np.arange(300), keep)
    for j in dropped:
        dt, dr = grasp_distances(T[j], T[keep])
        close = (dt < 0.01) & (dr < 0.5)
        assert np.any(close & (s[keep] >= s[j]))
    assert len(non_maximum_suppression(T, s, translation=0.01, rotation=0.5, max_keep=3)) == 3


def test_nms_rejects_mismatched_scores() -> None:
    with pytest.raises(GraspError, match="3 poses and 2 scores"):
        non_maximum_suppression(
            np.tile(np.eye(4), (3, 1, 1)), [1.0, 2.0], translation=0.1, rotation=0.1
        )


def test_voxel_cloud_averages_points_and_normals() -> None:
    rng = np.random.default_rng(0)
    P = rng.uniform(0, 0.1, (5000, 2))
    P = np.column_stack([P, np.zeros(len(P))])  # a plane z = 0
    N = np.tile([0.0, 0.0, 1.0], (len(P), 1)) + 0.05 * rng.standard_normal((len(P), 3))
    Q, M = voxel_cloud(P, N, 0.01)
    assert 90 <= len(Q) <= 121
    np.testing.assert_allclose(Q[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(M, axis=1), 1.0)
    assert np.all(M[:, 2] > 0.99)
    with pytest.raises(GraspError, match="non-finite"):
        voxel_cloud(np.full((3, 3), np.nan), np.ones((3, 3)), 0.01)
    with pytest.raises(GraspError, match="N > 0"):
        voxel_cloud(np.zeros((0, 3)), np.zeros((0, 3)), 0.01)


def test_local_frame_axis_follows_the_cylinder_axis(cylinder) -> None:
    P, N = voxel_cloud(cylinder.points, cylinder.normals, 0.004)
    side = np.flatnonzero((P[:, 2] > 0.03) & (P[:, 2] < 0.09))
    normal, axis = local_frames(P, N, side, radius=0.012)
    radial = P[side] * [1, 1, 0]
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.median(np.sum(normal * radial, axis=1)) > 0.995
    assert np.median(np.abs(axis[:, 2])) > 0.99
    np.testing.assert_allclose(np.sum(axis * normal, axis=1), 0.0, atol=1e-9)


def test_hand_rotations_are_gpd_frames() -> None:
    rng = np.random.default_rng(1)
    n = rng.standard_normal((20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    a = np.cross(n, rng.standard_normal((20, 3)))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    R = hand_rotations(n, a, num_closing=3, num_orientations=8)
    assert R.shape == (20, 24, 3, 3)
    flat = R.reshape(-1, 3, 3)
    np.testing.assert_allclose(
        flat.transpose(0, 2, 1) @ flat, np.broadcast_to(np.eye(3), flat.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(flat), 1.0)
    # hand axes are orthogonal to the normal; phi = 0 (k = 4 of 8) approaches along -normal
    np.testing.assert_allclose(np.einsum("sjk,sk->sj", R[:, :, :, 2], n), 0.0, atol=1e-12)
    np.testing.assert_allclose(R[:, 4, :, 0], -n, atol=1e-12)
    np.testing.assert_allclose(R[:, 4, :, 2], a, atol=1e-12)  # first closing plane: the axis


def test_config_from_mapping_checks_keys_and_ranges() -> None:
    cfg = from_mapping(GraspConfig, {"num_samples": 50, "friction": 0.4})
    assert cfg.num_samples == 50 and cfg.cone_cos == pytest.approx(math.cos(math.atan(0.4)))
    with pytest.raises(ConfigError, match="friction"):
        from_mapping(GraspConfig, {"friction": -1.0})
    with pytest.raises(ConfigError, match="unknown key"):
        from_mapping(GraspConfig, {"num_sample": 5})
