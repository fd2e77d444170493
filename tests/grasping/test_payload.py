"""The payload check: an object heavier than the pads hold by friction (``m g > 2 mu F``) is
refused with its numbers, one formula for grasp generation and physics validation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mobigrasp.errors import GraspError
from mobigrasp.grasping.gripper import (
    GRAVITY,
    check_payload,
    friction_capacity,
    get_gripper,
    payload_shortfall,
)
from mobigrasp.objects import cuboid


def test_capacity_is_two_pads_of_coulomb_friction() -> None:
    rng = np.random.default_rng(0)
    for mu, force in rng.uniform([0.1, 1.0], [1.5, 200.0], size=(20, 2)):
        assert friction_capacity(mu, force) == pytest.approx(2.0 * mu * force)
        # linear in each factor, and the shortfall switches exactly at the capacity
        assert friction_capacity(2 * mu, force) == pytest.approx(2 * friction_capacity(mu, force))
        limit = friction_capacity(mu, force) / GRAVITY
        assert payload_shortfall(0.999 * limit, mu, force) is None
        assert payload_shortfall(1.001 * limit, mu, force) is not None


def test_heavy_object_is_refused_with_its_numbers() -> None:
    heavy = cuboid(0.1, 0.1, 0.1, mass=20.0, name="heavy")
    rg6 = get_gripper("rg6")
    assert rg6.max_force == 120.0
    with pytest.raises(GraspError) as e:
        check_payload(heavy, rg6)
    msg = str(e.value)
    assert "'heavy' is too heavy for the rg6" in msg
    assert "mass 20 kg" in msg and "weight 196.2 N" in msg  # 20 kg x 9.81 m/s^2
    assert "2 mu F_max = 2 x 0.8 x 120 N = 192.0 N" in msg
    assert "mu = 0.8" in msg and "F_max = 120 N" in msg


def test_light_or_grippy_objects_pass() -> None:
    rg6 = get_gripper("rg6")
    check_payload(cuboid(0.1, 0.1, 0.1, mass=0.5, name="light"), rg6)
    heavy = cuboid(0.1, 0.1, 0.1, mass=20.0, name="rubber")
    grippy = dataclasses.replace(
        heavy, physical=dataclasses.replace(heavy.physical, friction=(1.0, 0.01, 0.0001))
    )
    check_payload(grippy, rg6)  # 196.2 N < 2 x 1.0 x 120 N
