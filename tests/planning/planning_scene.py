"""Helpers for the planning tests: grasps around a box standing on a table in front of DORA."""

from __future__ import annotations

import numpy as np

from mobigrasp.grasping.grasp_set import GraspSet

TABLE_TOP = 0.75
Q_READY = np.array([np.pi, -2.2, 2.0, -1.4, -1.57, 0.0])  # folded forward, hand up


def grasp_frame(approach: np.ndarray, closing: np.ndarray, centre: np.ndarray) -> np.ndarray:
    x = approach / np.linalg.norm(approach)
    y = closing - (closing @ x) * x
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, np.cross(x, y)], axis=1)
    T[:3, 3] = centre
    return T


def box_grasps(
    centre: np.ndarray, height: float, n_side: int = 12, n_top: int = 6, n_below: int = 3
) -> GraspSet:
    """Side grasps around a vertical box, top-down grasps, and some that point up."""
    poses = []
    for a in np.linspace(0, 2 * np.pi, n_side, endpoint=False):
        app = np.array([np.cos(a), np.sin(a), 0.0])
        poses.append(grasp_frame(-app, np.array([-np.sin(a), np.cos(a), 0.0]), centre))
    top = centre + np.array([0.0, 0.0, height / 2 - 0.02])
    for a in np.linspace(0, np.pi, n_top, endpoint=False):
        poses.append(
            grasp_frame(np.array([0.0, 0.0, -1.0]), np.array([np.cos(a), np.sin(a), 0.0]), top)
        )
    for a in np.linspace(0, np.pi, n_below, endpoint=False):
        poses.append(
            grasp_frame(np.array([0.3, 0.0, 0.95]), np.array([np.cos(a), np.sin(a), 0]), centre)
        )
    n = len(poses)
    rng = np.random.default_rng(7)
    sim = rng.uniform(0.3, 1.0, n)
    sim[::4] = np.nan
    return GraspSet(np.array(poses), np.full(n, 0.06), rng.uniform(0.2, 1.0, n), sim, "rg6", "base")
