"""The pipeline's view of the simulation: camera source, ground truth, safety monitor, views.

:class:`SimEnvironment` wraps a :class:`~mobigrasp.sim.SimWorld` and gives the pipeline exactly
what a real cell would: frames from the fixed camera (:meth:`read`), the camera's extrinsic
calibration, the table's box, and the robot through the :class:`~mobigrasp.robot.Robot`
protocol. For evaluation only it adds the ground truth (object and flange poses, masks) and a
monitor that counts, every ``monitor_steps`` physics steps, joint-limit violations, joint-speed
violations and robot-table contacts while the robot moves.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from mobigrasp.geometry import RigidTransform
from mobigrasp.perception.frame import RGBDFrame
from mobigrasp.perception.sources import frame_from_sim
from mobigrasp.planning.collision import Box
from mobigrasp.sim.render import SimFrame
from mobigrasp.sim.world import SimWorld

__all__ = ["SafetyCounts", "SimEnvironment"]


@dataclass
class SafetyCounts:
    """Monitor samples (one every ``monitor_steps`` physics steps) with a violation.

    Attributes:
        joint_limit: samples with an arm joint outside its limits.
        speed_limit: samples with an arm joint faster than its limit times ``speed_tolerance``.
        table_collision: samples with a contact between the robot and the table.
        samples: samples taken.
        max_speed_ratio: the largest |qd| / qd_max seen.
    """

    joint_limit: int = 0
    speed_limit: int = 0
    table_collision: int = 0
    samples: int = 0
    max_speed_ratio: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "joint_limit_violations": self.joint_limit,
            "speed_limit_violations": self.speed_limit,
            "robot_table_collisions": self.table_collision,
            "monitor_samples": self.samples,
            "max_speed_ratio": self.max_speed_ratio,
        }


class SimEnvironment:
    """A simulated cell for the pipeline (see module doc).

    Args:
        world: the scene (with DORA).
        monitor_steps: physics steps between monitor samples.
        speed_tolerance: a joint speed counts as a violation above ``qd_max`` times this
            (default 1.02: trajectories are timed at 98 % of the limits, and the PD tracking
            overshoots a planned speed by up to about 1 %; more is a real violation).
    """

    camera_frame = "camera"

    def __init__(
        self, world: SimWorld, *, monitor_steps: int = 10, speed_tolerance: float = 1.02
    ) -> None:
        if world.robot is None:
            from mobigrasp.errors import SimulationError

            raise SimulationError("the pipeline needs a scene with DORA (SceneConfig.robot)")
        self.world = world
        self.robot = world.robot
        self.last_frame: SimFrame | None = None
        self.counts = SafetyCounts()
        self.speed_tolerance = float(speed_tolerance)
        m = world.model
        self._arm_q = self.robot._arm_q
        self._arm_v = self.robot._arm_v
        arm = world.dora.arm
        self._q_min, self._q_max, self._qd_max = arm.q_min, arm.q_max, arm.qd_max
        roots = m.body_rootid[m.geom_bodyid]
        self._robot_geom = roots == m.body("base").id
        self._table_geom = m.geom_bodyid == m.body("table").id
        self._monitor_steps = int(monitor_steps)
        self._orig_step = world.step
        world.step = self._monitored_step  # type: ignore[method-assign]

    # --- what a real cell has ----------------------------------------------------------------
    def read(self) -> RGBDFrame:
        """A frame from the fixed camera (RGB + noisy depth, frame ``camera``)."""
        f = self.world.render()
        self.last_frame = f
        return frame_from_sim(
            f.rgb, f.depth, f.intrinsics.K, frame=self.camera_frame, timestamp=f.time
        )

    @property
    def T_world_camera(self) -> RigidTransform:
        """The camera's extrinsic calibration (OpenCV frame ``camera`` in the world)."""
        return self.world.T_world_camera.renamed("world", self.camera_frame)

    @property
    def table(self) -> Box:
        """The table as a box from the floor to its top, world frame."""
        t = self.world.config.table
        return Box.table(t.center, t.size, t.height, frame="world")

    # --- ground truth (evaluation only) -------------------------------------------------------
    def T_world_hand(self) -> RigidTransform:
        """Ground-truth pose of the tool flange."""
        return self.world.T_world_body("flange")

    def T_world_object(self, name: str) -> RigidTransform:
        """Ground-truth pose of object ``name``."""
        return self.world.T_world_object(name)

    def T_camera_base_true(self) -> RigidTransform:
        return (self.world.T_world_camera.inverse() @ self.world.T_world_base).renamed(
            self.camera_frame, "base"
        )

    def gripper_touches(self, name: str) -> bool:
        """True when both fingertip pads touch object ``name``."""
        m, d = self.world.model, self.world.data
        body = m.body(name).id
        pads = {m.geom(g).id for g in self.robot.gripper_names.pad_geoms}
        touching = set()
        for c in d.contact[: d.ncon]:
            for mine, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if int(mine) in pads and int(m.geom_bodyid[other]) == body:
                    touching.add(int(mine))
        return len(touching) == len(pads)

    def true_masks(self) -> dict[str, NDArray[np.bool_]]:
        """Ground-truth masks of the objects in the last frame."""
        if self.last_frame is None:
            self.read()
        assert self.last_frame is not None
        return {n: self.last_frame.mask(n) for n in self.world.object_names}

    # --- monitor ------------------------------------------------------------------------------
    def reset_counts(self) -> None:
        self.counts = SafetyCounts()

    def _monitored_step(self, n: int = 1) -> None:
        n, done = int(n), 0
        while done < n:
            k = min(self._monitor_steps, n - done)
            self._orig_step(k)
            done += k
            self._sample()

    def _sample(self) -> None:
        d = self.world.data
        c = self.counts
        c.samples += 1
        q = d.qpos[self._arm_q]
        if np.any(q < self._q_min - 1e-6) or np.any(q > self._q_max + 1e-6):
            c.joint_limit += 1
        ratio = float(np.max(np.abs(d.qvel[self._arm_v]) / self._qd_max))
        c.max_speed_ratio = max(c.max_speed_ratio, ratio)
        if ratio > self.speed_tolerance:
            c.speed_limit += 1
        if d.ncon:
            g1 = np.asarray(d.contact.geom1[: d.ncon])
            g2 = np.asarray(d.contact.geom2[: d.ncon])
            hit = (self._robot_geom[g1] & self._table_geom[g2]) | (
                self._robot_geom[g2] & self._table_geom[g1]
            )
            if hit.any():
                c.table_collision += 1

    # --- views --------------------------------------------------------------------------------
    def render_view(
        self,
        lookat: NDArray[np.float64],
        *,
        width: int = 640,
        height: int = 480,
        azimuth: float = -60.0,
        elevation: float = -25.0,
        distance: float = 1.6,
    ) -> NDArray[np.uint8]:
        """(H, W, 3) uint8 view of the scene from a free camera looking at ``lookat`` (3,) [m]."""
        mujoco.mj_forward(self.world.model, self.world.data)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = np.asarray(lookat, dtype=float).reshape(3)
        cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
        r = self.world._renderer.renderer(width, height)
        r.update_scene(self.world.data, camera=cam)
        return r.render().copy()

    def close(self) -> None:
        self.world.step = self._orig_step  # type: ignore[method-assign]
        self.world.close()
