"""The MuJoCo UR10 is built from the DH parameters: its kinematics equal ur10_fk."""

from __future__ import annotations

import mujoco
import numpy as np

from mobigrasp.robot import DoraSpec, ur10_fk, ur10_link_frames
from mobigrasp.sim import add_dora
from mobigrasp.sim.dora import ARM_JOINTS


def _site_pose(d: mujoco.MjData, name: str) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = d.site(name).xmat.reshape(3, 3)
    T[:3, 3] = d.site(name).xpos
    return T


def test_mujoco_fk_equals_dh_fk_at_random_configurations() -> None:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    add_dora(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(42)
    dora = DoraSpec()
    for _ in range(50):
        q = rng.uniform(dora.arm.q_min, dora.arm.q_max)
        for j, n in enumerate(ARM_JOINTS):
            d.joint(n).qpos[0] = q[j]
        d.qpos[:3] = rng.uniform(-2, 2, 3)  # the base moves the arm rigidly
        mujoco.mj_kinematics(m, d)
        T_arm = np.linalg.inv(_site_pose(d, "arm_base")) @ _site_pose(d, "flange")
        np.testing.assert_allclose(T_arm, ur10_fk(q), atol=1e-9)
        frames = ur10_link_frames(q)
        T_w_arm = _site_pose(d, "arm_base")
        for i in range(5):  # link body i+2 sits at DH frame i+1
            p = d.body(f"ur10_link{i + 2}").xpos
            np.testing.assert_allclose(np.linalg.inv(T_w_arm) @ [*p, 1], frames[i][:, 3], atol=1e-9)


def test_degree_compiler_setting_keeps_radian_limits() -> None:
    spec = mujoco.MjSpec()  # compiler.degree defaults to True
    add_dora(spec)
    m = spec.compile()
    np.testing.assert_allclose(m.joint("ur10_elbow").range, [-np.pi, np.pi])


def test_model_masses_and_torque_limits_come_from_the_spec() -> None:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    add_dora(spec)
    m = spec.compile()
    dora = DoraSpec()
    masses = [m.body(f"ur10_link{i + 1}").mass[0] for i in range(6)]
    np.testing.assert_allclose(masses, dora.arm.link_mass)
    np.testing.assert_allclose(m.body("base").mass[0], dora.base.mass)
    ranges = np.array([m.actuator(f"{n}_pos").forcerange for n in ARM_JOINTS])
    np.testing.assert_allclose(ranges[:, 1], dora.arm.tau_max)
