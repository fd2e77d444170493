"""Generation in parallel (process pool and a real local Ray instance) and on the YCB scans."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_models import YCB, box_model, cylinder_model, ycb_model
from test_generate import assert_collision_free

from mobigrasp.errors import GraspError
from mobigrasp.grasping import GraspConfig, generate_grasps, generate_grasps_many, rg6

SMALL = GraspConfig(num_samples=40, num_selected=50)


def _same(a, b) -> None:
    for name, arr in a.to_arrays().items():
        np.testing.assert_array_equal(arr, b.to_arrays()[name])


def test_local_pool_matches_serial() -> None:
    models = [cylinder_model(0.03, 0.1), box_model((0.05, 0.06, 0.1))]
    pool = generate_grasps_many(models, rg6(), SMALL, seeds=[3, 4], backend="local", workers=2)
    for m, s, g in zip(models, [3, 4], pool):
        _same(g, generate_grasps(m, rg6(), SMALL, seed=s))
    with pytest.raises(GraspError, match="2 models but 1 seeds"):
        generate_grasps_many(models, rg6(), SMALL, seeds=[1])


@pytest.mark.slow
def test_ray_backend_matches_local() -> None:
    ray = pytest.importorskip("ray")
    models = [cylinder_model(0.03, 0.1), box_model((0.05, 0.06, 0.1))]
    local = generate_grasps_many(models, rg6(), SMALL, seeds=[7, 8], backend="serial")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        remote = generate_grasps_many(models, rg6(), SMALL, seeds=[7, 8], backend="ray")
    finally:
        ray.shutdown()
    assert [len(g) for g in remote] == [len(g) for g in local]
    for a, b in zip(local, remote):
        _same(a, b)


@pytest.mark.slow
@pytest.mark.parametrize("name", YCB)
def test_ycb_scans_get_100_rg6_grasps(shared_data, name: str) -> None:
    model = ycb_model(shared_data, name)
    g = generate_grasps(model, rg6(), seed=0)
    assert len(g) >= 100
    assert np.all((g.quality > 0) & (g.quality <= 1))
    assert np.all(g.widths + GraspConfig().clearance <= rg6().max_width + 1e-9)
    assert_collision_free(model, g, rg6())
