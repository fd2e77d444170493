"""The MuJoCo RG6 follows the gripper model of mobigrasp.grasping: width-depth curve, stroke,
force limit, parallel fingertips, and it attaches to a parent body."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobigrasp.errors import ConfigError, SimulationError
from mobigrasp.grasping.gripper import gpd_hand, rg6
from mobigrasp.sim.physics import ContactSettings, set_object_contact
from mobigrasp.sim.rg6 import (
    RG6Names,
    add_rg6,
    gripper_width,
    pad_positions,
    rg6_spec,
    set_grip_force,
    set_opening,
    set_tcp_width,
)


def _settle(model: mujoco.MjModel, data: mujoco.MjData, seconds: float) -> None:
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)


_SPEC, _NAMES = rg6_spec(free=False)
_FIXED = (_SPEC.compile(), _NAMES)


@pytest.fixture(scope="module")
def fixed_rg6() -> tuple[mujoco.MjModel, RG6Names]:
    spec, names = rg6_spec(free=False)
    return spec.compile(), names


@pytest.mark.parametrize("width", [0.01, 0.04, 0.08, 0.12, 0.155])
def test_width_depth_curve_matches_gripper_model(fixed_rg6, width: float) -> None:
    model, names = fixed_rg6
    data = mujoco.MjData(model)
    g = rg6()
    set_opening(model, data, names, 0.08)  # start elsewhere, let the servo move the fingers
    data.ctrl[0] = width
    _settle(model, data, 1.0)
    pads = pad_positions(model, data, names)
    # the flange is at the world origin with approach = -z world, closing = +x world
    separation = pads[0, 0] - pads[1, 0]
    depth = -pads.mean(axis=0)[2]
    assert separation == pytest.approx(width, abs=1.5e-3)
    assert gripper_width(model, data, names) == pytest.approx(separation, abs=1e-6)
    assert depth == pytest.approx(float(g.tcp_depth(width)), abs=1.5e-3)
    assert depth - g.flange_to_palm == pytest.approx(float(g.finger_depth(width)), abs=1.5e-3)
    # fingertips stay parallel to the hand and level with each other
    for site in names.pad_sites:
        R = data.site_xmat[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)].reshape(3, 3)
        assert np.allclose(R, np.diag([1.0, -1.0, -1.0]), atol=2e-3)
    assert abs(pads[0, 2] - pads[1, 2]) < 1e-3 and abs(pads[0, 1] - pads[1, 1]) < 1e-3


def test_set_opening_is_consistent_with_the_loops(fixed_rg6) -> None:
    model, names = fixed_rg6
    data = mujoco.MjData(model)
    for width in (0.0, 0.07, 0.16):
        set_opening(model, data, names, width)
        assert gripper_width(model, data, names) == pytest.approx(width, abs=1e-9)
        assert np.abs(data.efc_pos[: data.ne]).max() < 1e-9  # loops closed exactly


@settings(max_examples=40, deadline=None)
@given(width=st.floats(0.0, 0.16))
def test_kinematics_equal_the_width_curve_anywhere_in_the_stroke(width: float) -> None:
    model, names = _FIXED
    data = mujoco.MjData(model)
    set_opening(model, data, names, width)
    pads = pad_positions(model, data, names)
    assert pads[0, 0] - pads[1, 0] == pytest.approx(width, abs=1e-9)
    assert -pads.mean(axis=0)[2] == pytest.approx(float(rg6().tcp_depth(width)), abs=1e-9)


@pytest.mark.parametrize("command", [-0.05, 0.3])
def test_stroke_limits_hold(fixed_rg6, command: float) -> None:
    model, names = fixed_rg6
    data = mujoco.MjData(model)
    set_opening(model, data, names, 0.08)
    data.ctrl[0] = command
    _settle(model, data, 1.0)
    w = gripper_width(model, data, names)
    assert -1e-3 <= w <= 0.160 + 1e-3
    assert w == pytest.approx(min(max(command, 0.0), 0.160), abs=1.5e-3)


@pytest.mark.parametrize("force", [25.0, 120.0])
def test_grip_force_is_limited(force: float) -> None:
    spec, names = rg6_spec(free=False)
    box = spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.025, 0.02, 0.01], pos=[0, 0, -0.222]
    )
    set_object_contact(box, (0.8, 0.005, 1e-4))
    # frictionless: with friction the pads' slide along the box while the linkage closes leaves
    # a stuck tangential force that also loads the linkage (real, but not what is tested here)
    box.condim = 1
    model = spec.compile()
    set_grip_force(model, names, force)
    model.opt.gravity[:] = 0.0  # the fingers' weight along the approach would add to the grip
    data = mujoco.MjData(model)
    set_opening(model, data, names, 0.08)
    data.ctrl[0] = 0.0  # squeeze: the command is far below the box's width
    _settle(model, data, 1.0)
    assert gripper_width(model, data, names) == pytest.approx(0.05, abs=5e-4)
    assert abs(data.actuator_force[0]) <= force + 1e-9
    normal = np.zeros(2)
    pads = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names.pad_geoms]
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        for k, p in enumerate(pads):
            if p in (c.geom1, c.geom2):
                mujoco.mj_contactForce(model, data, i, f6)
                normal[k] += f6[0]
    assert normal == pytest.approx([force, force], rel=0.03)


def test_grip_force_outside_the_rg6_range_is_refused(fixed_rg6) -> None:
    model, names = fixed_rg6
    with pytest.raises(ConfigError, match=r"\[25.0, 120.0\]"):
        set_grip_force(model, names, 200.0)
    with pytest.raises(ConfigError):
        rg6_spec(grip_force=10.0)


def test_tcp_site_follows_the_width(fixed_rg6) -> None:
    model, names = fixed_rg6
    data = mujoco.MjData(model)
    for width in (0.02, 0.15):
        set_tcp_width(model, names, width)
        set_opening(model, data, names, width)
        tcp = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.tcp_site)]
        assert np.allclose(tcp, pad_positions(model, data, names).mean(axis=0), atol=1e-6)


def test_attaches_to_a_parent_with_a_prefix_and_twice() -> None:
    spec = mujoco.MjSpec()
    arm = spec.worldbody.add_body(name="wrist", pos=[0.3, 0, 1.0])
    a = add_rg6(arm, spec, prefix="a/", pos=(0, 0, 0.01))
    b = add_rg6(spec.worldbody, spec, prefix="b/", pos=(1, 0, 1))
    model = spec.compile()
    assert model.nu == 2 and model.neq == 6
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, a.names.base) >= 0
    assert model.body_parentid[
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, a.names.base)
    ] == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "wrist")
    with pytest.raises(SimulationError, match="c/width"):
        set_grip_force(model, RG6Names.with_prefix("c/"), 50.0)
    assert b.names.pad_geoms == ("b/left_pad", "b/right_pad")


def test_rigid_hand_is_refused() -> None:
    with pytest.raises(ConfigError, match="linkage"):
        add_rg6(mujoco.MjSpec().worldbody, mujoco.MjSpec(), gripper=gpd_hand())


def test_free_gripper_floats_under_gravity_compensation() -> None:
    spec, names = rg6_spec(free=True)
    model = spec.compile()
    data = mujoco.MjData(model)
    set_opening(model, data, names, 0.1)
    _settle(model, data, 0.5)
    assert np.linalg.norm(data.qpos[:3]) < 1e-3  # did not fall
    assert gripper_width(model, data, names) == pytest.approx(0.1, abs=1e-3)


def test_contact_settings_reach_the_model() -> None:
    mj = mujoco
    spec, names = rg6_spec(contact=ContactSettings(cone="pyramidal", timestep=0.001, condim=6))
    model = spec.compile()
    assert model.opt.cone == mj.mjtCone.mjCONE_PYRAMIDAL and model.opt.timestep == 0.001
    pad = mj.mj_name2id(model, mj.mjtObj.mjOBJ_GEOM, names.pad_geoms[0])
    assert model.geom_condim[pad] == 6
    model = rg6_spec()[0].compile()
    assert model.opt.cone == mj.mjtCone.mjCONE_ELLIPTIC and model.opt.impratio == 10.0
    assert model.opt.integrator == mj.mjtIntegrator.mjINT_IMPLICITFAST
