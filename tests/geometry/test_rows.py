"""The thesis' flat rows: exact round trips."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mobigrasp.geometry import (
    grasps_from_rows14,
    matrices_from_rows12,
    rows12_from_matrices,
    rows14_from_grasps,
)


def test_rows_round_trip() -> None:
    rng = np.random.default_rng(1)
    T = np.tile(np.eye(4), (5, 1, 1))
    T[:, :3, :3] = Rotation.random(5, random_state=rng).as_matrix()
    T[:, :3, 3] = rng.normal(size=(5, 3))
    rows = rows12_from_matrices(T)
    assert rows.shape == (5, 12)
    # layout: [r11 r12 r13 x r21 ...]
    assert rows[0, 3] == T[0, 0, 3] and rows[0, 1] == T[0, 0, 1] and rows[0, 11] == T[0, 2, 3]
    np.testing.assert_array_equal(matrices_from_rows12(rows), T)
    w, s = rng.uniform(size=5), rng.uniform(size=5)
    T2, w2, s2 = grasps_from_rows14(rows14_from_grasps(T, w, s))
    np.testing.assert_array_equal(T2, T)
    np.testing.assert_array_equal(w2, w)
    np.testing.assert_array_equal(s2, s)


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(ValueError, match=r"\(N, 12\)"):
        matrices_from_rows12(np.zeros((3, 13)))
    with pytest.raises(ValueError, match=r"\(N, 14\)"):
        grasps_from_rows14(np.zeros((3, 12)))
