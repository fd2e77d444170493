"""Refinement along the camera rays: known poses recovered, the stereo noise model pays off."""

from __future__ import annotations

import numpy as np
import pytest

from mobigrasp.objects.model import ObjectModel
from mobigrasp.objects.primitives import cuboid
from mobigrasp.perception.pose_refine import ray_cost, ray_costs, ray_refine, ray_refine_many
from mobigrasp.perception.pose_scoring import _model_data, noise_sigma

COEFF = 0.0037  # ZED2 HD720: sigma_z = COEFF z^2


def _pose(distance: float, yaw: float) -> np.ndarray:
    """T_camera_object: the object on a table seen from above at 35 deg, ``distance`` away."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("x", -(np.pi / 2 + np.radians(35.0))).as_matrix()
    T[:3, :3] = T[:3, :3] @ Rotation.from_euler("z", yaw).as_matrix()
    T[:3, 3] = [0.02, 0.05, distance]
    return T


def _view(model: ObjectModel, T: np.ndarray, noise: bool, seed: int, n: int = 400) -> np.ndarray:
    """Points (n, 3) [m] where the camera's rays hit the posed mesh, moved along their rays by
    the stereo noise when ``noise``."""
    import open3d as o3d

    mesh = model.to_trimesh()
    scene = o3d.t.geometry.RaycastingScene()
    v = np.asarray(mesh.vertices) @ T[:3, :3].T + T[:3, 3]
    scene.add_triangles(
        o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(np.asarray(mesh.faces, np.uint32))
    )
    rng = np.random.default_rng(seed)
    c = T[:3, 3] / np.linalg.norm(T[:3, 3])
    d = c + rng.uniform(-0.06, 0.06, (20 * n, 3)) / np.linalg.norm(T[:3, 3])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rays = np.hstack([np.zeros_like(d), d]).astype(np.float32)
    t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(float)
    hit = np.isfinite(t)
    d, t = d[hit][:n], t[hit][:n]
    assert len(t) == n, "the test view needs more rays on the object"
    if noise:
        t = t + rng.standard_normal(n) * COEFF * t**2
    return d * t[:, None]


def _add_s(model: ObjectModel, A: np.ndarray, B: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    p = np.asarray(model.points)
    return float(cKDTree(p @ A[:3, :3].T + A[:3, 3]).query(p @ B[:3, :3].T + B[:3, 3])[0].mean())


@pytest.fixture(scope="module")
def box() -> ObjectModel:
    return cuboid(0.10, 0.045, 0.03, name="blister")


def _nudged(T: np.ndarray, shift: float, turn: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    out = T.copy()
    out[:3, :3] = Rotation.from_rotvec([0.3 * turn, -0.5 * turn, turn]).as_matrix() @ T[:3, :3]
    out[:3, 3] += [shift, -0.5 * shift, 0.3 * shift]
    return out


def test_exact_depths_recover_a_nudged_pose(box: ObjectModel) -> None:
    T = _pose(1.2, 0.4)
    q = _view(box, T, noise=False, seed=0)
    sigma = noise_sigma(q[:, 2], COEFF)
    start = _nudged(T, 0.004, np.radians(3.0))
    T_ref, cost = ray_refine(box, q, start, sigma, iterations=10)
    assert _add_s(box, T_ref, T) < 0.0005
    assert _add_s(box, start, T) > 0.002
    assert cost < ray_cost(box, q, start, sigma)
    assert cost == pytest.approx(ray_cost(box, q, T_ref, sigma), abs=1e-9)
    # the truth explains every exact depth
    assert ray_cost(box, q, T, sigma) < 1e-6


def test_ray_residuals_beat_nearest_point_icp_on_far_noisy_views(box: ObjectModel) -> None:
    """At 1.8 m the noise (12 mm) is a third of the box's height: nearest-point ICP from the
    true pose drifts, the refinement along the rays stays close (mean over eight views)."""
    import open3d as o3d

    reg = o3d.pipelines.registration
    data = _model_data(box)
    ours, icp = [], []
    for seed in range(8):
        T = _pose(1.8, 0.5 * seed)
        q = _view(box, T, noise=True, seed=seed)
        sigma = noise_sigma(q[:, 2], COEFF)
        ours.append(_add_s(box, ray_refine(box, q, T, sigma, iterations=10)[0], T))
        k = 2.0 * float(np.median(sigma))
        res = reg.registration_icp(
            o3d.geometry.PointCloud(o3d.utility.Vector3dVector(q)),
            data.o3d_cloud(10**6),
            2.0 * k,
            np.linalg.inv(T),
            reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=k)),
            reg.ICPConvergenceCriteria(max_iteration=30),
        )
        icp.append(_add_s(box, np.linalg.inv(np.asarray(res.transformation)), T))
    assert np.mean(ours) < 0.75 * np.mean(icp), (ours, icp)
    assert np.mean(ours) < 0.003


def test_a_pose_off_the_view_is_kept_and_costs_the_most(box: ObjectModel) -> None:
    T = _pose(1.2, 0.0)
    q = _view(box, T, noise=False, seed=1)
    sigma = noise_sigma(q[:, 2], COEFF)
    away = T.copy()
    away[:3, 3] += [0.5, 0.0, 0.0]  # every ray misses the model
    T_ref, cost = ray_refine(box, q, away, sigma)
    assert np.array_equal(T_ref, away)
    assert cost == pytest.approx(1.0)


def test_rays_that_miss_pull_the_model_back_over_the_view(box: ObjectModel) -> None:
    """Started 2 cm off, a quarter to two fifths of the rays miss the model and carry no depth
    residual; their sideways pull brings every start back, without it most stay millimetres
    off."""
    pulled, free = [], []
    for seed in range(6):
        T = _pose(1.5, 0.7 * seed)
        q = _view(box, T, noise=False, seed=seed)
        sigma = noise_sigma(q[:, 2], COEFF)
        start = _nudged(T, 0.02, 0.0)
        assert ray_cost(box, q, start, sigma) > 0.2  # many rays miss
        pulled.append(_add_s(box, ray_refine(box, q, start, sigma, iterations=10)[0], T))
        free.append(
            _add_s(box, ray_refine(box, q, start, sigma, iterations=10, miss_sigma=0.0)[0], T)
        )
    assert max(pulled) < 0.0005, pulled
    assert np.mean(free) > 0.002, free


def test_many_starts_are_refined_each_as_alone(box: ObjectModel) -> None:
    T = _pose(1.4, 0.3)
    q = _view(box, T, noise=True, seed=3)
    sigma = noise_sigma(q[:, 2], COEFF)
    starts = np.stack([_nudged(T, 0.004 * k, np.radians(2.0 * k)) for k in range(4)])
    starts[3, :3, 3] += [0.5, 0.0, 0.0]  # one start off the view: kept, cost 1
    Ts, costs = ray_refine_many(box, q, starts, sigma)
    assert Ts.shape == (4, 4, 4) and costs.shape == (4,)
    for S, T_many, c_many in zip(starts, Ts, costs):
        T_one, c_one = ray_refine(box, q, S, sigma)
        np.testing.assert_allclose(T_many, T_one, atol=1e-9)
        assert c_many == pytest.approx(c_one, abs=1e-12)
    np.testing.assert_array_equal(Ts[3], starts[3])
    assert costs[3] == pytest.approx(1.0)
    np.testing.assert_allclose(ray_costs(box, q, Ts, sigma), costs, atol=1e-12)
    assert all(ray_cost(box, q, S, sigma) >= c for S, c in zip(starts, costs))
