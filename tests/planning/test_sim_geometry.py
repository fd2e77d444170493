"""Planning's collision geometry covers what collides in the simulation.

The MuJoCo model of DORA (``mobigrasp.sim``: ``add_dora`` + ``add_rg6``) is built here, put in
random arm configurations and gripper openings, and points sampled over every colliding geom of
the arm (links 2 to 6) and the gripper must lie inside planning's arm capsules
(:meth:`PlanningModel.link_points`, ``link_radius``) or hand boxes (:func:`hand_boxes`), grown
by 1 mm. Planning itself never imports the simulation; only this test does.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mobigrasp.planning import dora_planning_model, hand_boxes
from mobigrasp.sim import add_dora, add_rg6
from mobigrasp.sim.dora import ARM_JOINTS
from mobigrasp.sim.rg6 import RG6Names, set_opening

MARGIN = 1e-3  # [m]


@pytest.fixture(scope="module")
def sim():
    spec = mujoco.MjSpec()
    add_rg6(add_dora(spec), spec, prefix="rg6/")
    m = spec.compile()
    return m, mujoco.MjData(m)


def _geom_points(m: mujoco.MjModel, d: mujoco.MjData, g: int, rng) -> np.ndarray:
    """(K, 3) [m] world points on and in geom g: its corners, faces' points, capsule surface."""
    size, R, c = m.geom_size[g], d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
        u = rng.uniform(-1.0, 1.0, (400, 3))
        k = rng.integers(0, 3, 400)
        u[np.arange(400), k] = np.sign(u[np.arange(400), k])  # onto a face
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
        local = np.concatenate([u, signs]) * size
    elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
        r, half = size[0], size[1]
        v = rng.normal(size=(400, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        axis = np.zeros((400, 3))
        axis[:, 2] = rng.choice([-half, half, *rng.uniform(-half, half, 8)], 400)
        local = axis + r * v  # on the surface, ends and hemispheres included
    else:
        raise AssertionError(f"geom {m.geom(g).name}: add sampling for type {m.geom_type[g]}")
    return local @ R.T + c


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, S) distances [m] of points (K, 3) to segments a -> b (S, 3)."""
    ab = b - a
    t = np.clip(np.einsum("ksj,sj->ks", p[:, None] - a, ab) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    return np.linalg.norm(p[:, None] - (a + t[..., None] * ab), axis=-1)


def _in_boxes(p: np.ndarray, c: np.ndarray, R: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(K,) whether each point is in at least one box (B boxes: c (B, 3), R (B, 3, 3))."""
    local = np.einsum("kbj,bji->kbi", p[:, None] - c, R)
    return np.any(np.all(np.abs(local) <= h + MARGIN, axis=-1), axis=1)


def test_planning_capsules_and_hand_boxes_cover_the_sim_geoms(sim) -> None:
    m, d = sim
    model = dora_planning_model()
    names = RG6Names.with_prefix("rg6/")
    rng = np.random.default_rng(42)
    qadr = [m.joint(j).qposadr[0] for j in ARM_JOINTS]
    body_name = [m.body(m.geom_bodyid[g]).name for g in range(m.ngeom)]
    arm_geoms = [
        g
        for g in range(m.ngeom)
        if body_name[g].startswith("ur10_link") and body_name[g] != "ur10_link1"
    ]
    hand_geoms = [
        g for g in range(m.ngeom) if body_name[g].startswith("rg6/") and m.geom_contype[g] != 0
    ]
    assert len(arm_geoms) == 5 and len(hand_geoms) >= 5
    g_min, g_max = model.gripper.min_width, model.gripper.max_width
    for _ in range(25):
        q = rng.uniform(model.kin.q_min, model.kin.q_max)
        w = float(rng.uniform(g_min, g_max))
        d.qpos[:] = 0.0  # the base at the world origin: world = base frame
        d.qpos[qadr] = q
        set_opening(m, d, names, w)
        P = model.link_points(q)
        a, b = P[1:6], P[2:7]
        r = np.asarray(model.link_radius[1:])
        for g in arm_geoms:
            pts = _geom_points(m, d, g, rng)
            excess = (_segment_distance(pts, a, b) - r).min(axis=1)
            assert excess.max() <= MARGIN, (m.geom(g).name, excess.max())
        c, R, h = hand_boxes(model, model.grasp_frames(q, w), w)
        for g in hand_geoms:
            pts = _geom_points(m, d, g, rng)
            inside = _in_boxes(pts, c[0], R[0], h[0])
            assert inside.all(), (m.geom(g).name, w, pts[~inside][:3])
