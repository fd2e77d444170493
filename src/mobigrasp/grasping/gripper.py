"""Parallel-jaw gripper models: GPD's hand geometry and the OnRobot RG6 linkage.

The grasp frame (one definition, drawn in docs/conventions.md):

- origin: the grasp centre, midway between the two fingertip pads at the commanded width;
- x: approach, from the palm towards the object along the fingers;
- y: closing direction (GPD's "binormal"); the fingers sit at y = +-width/2;
- z: x cross y (GPD's hand "axis"), along the fingers' height.

The palm (where the fingers start) lies ``finger_depth(width)`` behind the grasp centre along -x,
and the tool flange ``tcp_depth(width)`` behind it. For the RG6 both depend on the opening width
through its parallelogram linkage; for a GPD hand they are constant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.config import bounds
from mobigrasp.errors import ConfigError, GraspError

if TYPE_CHECKING:  # the payload check reads a model's mass and friction only
    from mobigrasp.objects.model import ObjectModel

__all__ = [
    "GRAVITY",
    "GRIPPERS",
    "HandGeometry",
    "ParallelJawGripper",
    "check_payload",
    "friction_capacity",
    "get_gripper",
    "gpd_hand",
    "gravity_lever",
    "grip_force_for",
    "payload_shortfall",
    "rg6",
]

GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True)
class HandGeometry:
    """GPD's hand parameters [m] (names as in GPD's config files).

    Attributes:
        finger_width: finger thickness along the closing direction (y).
        hand_outer_diameter: outer span of the open hand along y, both fingers included.
        hand_depth: finger length along the approach direction (x).
        hand_height: finger height along the hand axis (z).
        init_bite: how far the object reaches into the closing region at the least.
    """

    finger_width: float = field(default=0.01, metadata=bounds(1e-4, 0.1))
    hand_outer_diameter: float = field(default=0.12, metadata=bounds(1e-3, 0.5))
    hand_depth: float = field(default=0.06, metadata=bounds(1e-3, 0.3))
    hand_height: float = field(default=0.02, metadata=bounds(1e-3, 0.2))
    init_bite: float = field(default=0.01, metadata=bounds(0.0, 0.1))


@dataclass(frozen=True)
class ParallelJawGripper:
    """A two-finger gripper: stroke, force, finger and palm geometry, and its depth curve.

    Attributes:
        name: identifier used in the object library (``rg6``, ``gpd``).
        min_width, max_width: stroke [m] (inner distance between the fingertip pads).
        min_force, max_force: grip force range [N].
        finger_thickness: pad thickness along y [m].
        finger_height: pad height along z [m].
        pad_length: fingertip pad length along x [m]; the grasp centre is its middle.
        palm_size: (x, y, z) size of the hand body behind the palm plane [m].
        flange_to_palm: tool flange to palm plane along x [m].
        link_length: linkage finger length [m]; 0 for a rigid parallel hand.
        width_offset: opening at theta = 0 [m] (RG6: w = width_offset + 2 L sin theta).
        fixed_depth: finger depth ahead of the palm when ``link_length`` is 0 [m].
    """

    name: str
    min_width: float
    max_width: float
    min_force: float
    max_force: float
    finger_thickness: float
    finger_height: float
    pad_length: float
    palm_size: tuple[float, float, float]
    flange_to_palm: float
    link_length: float = 0.0
    width_offset: float = 0.0
    fixed_depth: float = 0.06

    # --- the width curve --------------------------------------------------------------------
    def check_width(self, width: ArrayLike) -> NDArray[np.float64]:
        """Widths as an array [m], refused when outside the stroke."""
        w = np.asarray(width, dtype=float)
        if (
            np.any(~np.isfinite(w))
            or np.any(w < self.min_width - 1e-9)
            or np.any(w > self.max_width + 1e-9)
        ):
            bad = w[~((w >= self.min_width - 1e-9) & (w <= self.max_width + 1e-9))]
            raise GraspError(
                f"{self.name}: width {bad.ravel()[:3]} m is outside the stroke "
                f"[{self.min_width}, {self.max_width}] m"
            )
        return np.clip(w, self.min_width, self.max_width)

    def finger_angle(self, width: ArrayLike) -> NDArray[np.float64]:
        """Linkage angle theta [rad] at an opening width [m] (0 for a rigid hand)."""
        w = self.check_width(width)
        if self.link_length == 0.0:
            return np.zeros_like(w)
        return np.arcsin(np.clip((w - self.width_offset) / (2.0 * self.link_length), -1.0, 1.0))

    def finger_depth(self, width: ArrayLike) -> NDArray[np.float64]:
        """Palm plane to the grasp centre (fingertip pad middle) along x [m], at ``width``."""
        if self.link_length == 0.0:
            return np.full_like(self.check_width(width), self.fixed_depth)
        return self.link_length * np.cos(self.finger_angle(width))

    def tcp_depth(self, width: ArrayLike) -> NDArray[np.float64]:
        """Tool flange to the grasp centre along x [m], at ``width``: the width-dependent TCP."""
        return self.flange_to_palm + self.finger_depth(width)

    def T_grasp_flange(self, width: float) -> NDArray[np.float64]:
        """Pose (4, 4) of the tool flange in the grasp frame at ``width``; flange z = approach.

        The flange frame has z along the approach (x of the grasp frame) and x along the
        closing direction (y of the grasp frame), so ``T_world_flange = T_world_grasp @ this``.
        """
        d = float(self.tcp_depth(width))
        T = np.eye(4)
        # flange axes in grasp coordinates: x_f = y_g, y_f = z_g, z_f = x_g
        T[:3, :3] = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        T[:3, 3] = [-d, 0.0, 0.0]
        return T

    def closed_frames(
        self, T_frame_grasp: ArrayLike, width_open: ArrayLike, width: ArrayLike
    ) -> NDArray[np.float64]:
        """Grasp frames (N, 4, 4) [m] once the hand has gone from ``width_open`` (N,) to
        ``width`` (N,) [m] with the flange held: the centre moves along the approach by
        ``tcp_depth(width) - tcp_depth(width_open)`` (forward as the RG6 closes; 0 for a rigid
        hand). Same frame as ``T_frame_grasp`` (N, 4, 4)."""
        G = np.array(T_frame_grasp, dtype=float, copy=True).reshape(-1, 4, 4)
        shift = self.tcp_depth(width) - self.tcp_depth(width_open)
        G[:, :3, 3] += np.broadcast_to(shift, (len(G),))[:, None] * G[:, :3, 0]
        return G

    def hand_geometry(self, width: float) -> HandGeometry:
        """The equivalent GPD hand at an opening ``width`` (for candidate search)."""
        w = float(self.check_width(width))
        return HandGeometry(
            finger_width=self.finger_thickness,
            hand_outer_diameter=w + 2.0 * self.finger_thickness,
            hand_depth=float(self.finger_depth(w)) + self.pad_length / 2.0,
            hand_height=self.finger_height,
            init_bite=min(0.01, self.pad_length / 2.0),
        )


def rg6() -> ParallelJawGripper:
    """The OnRobot RG6 from public figures.

    Stroke 0-160 mm and force 25-120 N (OnRobot RG6 datasheet). Linkage: finger link about
    80 mm, width about 8.4 mm + 160 mm sin(theta), fingertip depth about 80 mm cos(theta), so
    about 54 mm of depth travel over the stroke. Pad and body sizes and the flange-to-pivot
    distance (0.145 m) are estimates from the datasheet drawing.
    """
    return ParallelJawGripper(
        name="rg6",
        min_width=0.0,
        max_width=0.160,
        min_force=25.0,
        max_force=120.0,
        finger_thickness=0.012,
        finger_height=0.030,
        pad_length=0.020,
        palm_size=(0.145, 0.090, 0.060),
        flange_to_palm=0.145,
        link_length=0.080,
        width_offset=0.0084,
    )


def gpd_hand(hand: HandGeometry | None = None) -> ParallelJawGripper:
    """A rigid parallel hand with GPD's geometry (the thesis' GPD configuration by default)."""
    h = hand or HandGeometry()
    return ParallelJawGripper(
        name="gpd",
        min_width=0.0,
        max_width=h.hand_outer_diameter - 2.0 * h.finger_width,
        min_force=10.0,
        max_force=100.0,
        finger_thickness=h.finger_width,
        finger_height=h.hand_height,
        pad_length=2.0 * h.init_bite,
        palm_size=(0.05, h.hand_outer_diameter, h.hand_height),
        flange_to_palm=0.05,
        fixed_depth=h.hand_depth - h.init_bite,
    )


GRIPPERS = {"rg6": rg6, "gpd": gpd_hand}


def get_gripper(name: str) -> ParallelJawGripper:
    """A gripper model by name; the error lists the known names."""
    try:
        return GRIPPERS[name]()
    except KeyError:
        raise ConfigError(f"unknown gripper {name!r}; known: {', '.join(GRIPPERS)}") from None


# --- payload: can the pads hold the object's weight by friction? ------------------------------
def friction_capacity(mu: float, force: float) -> float:
    """[N] the largest weight two pads squeezing with ``force`` [N] hold by friction alone, at
    sliding friction ``mu``: ``2 mu force`` (each pad carries at most ``mu force``)."""
    return 2.0 * float(mu) * float(force)


def payload_shortfall(mass: float, mu: float, force: float, force_name: str = "F") -> str | None:
    """Why two pads squeezing with ``force`` [N] cannot hold ``mass`` [kg] at sliding friction
    ``mu``, with the numbers: its weight ``mass g`` exceeds :func:`friction_capacity` (``force``
    called ``force_name`` in the text). None when they can."""
    weight = GRAVITY * float(mass)
    capacity = friction_capacity(mu, force)
    if weight <= capacity:
        return None
    return (
        f"mass {float(mass):g} kg, weight {weight:.1f} N exceeds the friction capacity "
        f"2 mu {force_name} = 2 x {float(mu):g} x {float(force):g} N = {capacity:.1f} N"
    )


def grip_force_for(
    mass: float,
    mu: float,
    gripper: ParallelJawGripper,
    safety: float,
    *,
    lever: float = 0.0,
    torsion: float = 0.0,
) -> float:
    """[N] the grip force that holds ``mass`` [kg] with ``safety`` times its load to spare,
    within the gripper's force range: a light object is closed on softly (the RG6's 25 N), which
    turns it less while the fingers close (bench/closing.py).

    Two loads: the weight, held by sliding friction ``mu`` at the two pads (``m g / (2 mu)``),
    and, when the closing axis passes ``lever`` [m] beside the centre of mass
    (:func:`gravity_lever`), the weight's moment about that axis, held by each pad's friction
    over its contact (a line contact along the pad: a mean lever of ``pad_length / 4``) and its
    torsional friction ``torsion`` [m] (MuJoCo's coefficient: the moment per newton of normal
    force). A drill held at its body's end turns out of a grip that holds its weight."""
    weight = GRAVITY * float(mass)
    mu = max(float(mu), 1e-6)
    linear = weight / (2.0 * mu)
    turning = weight * abs(float(lever)) / (2.0 * (mu * gripper.pad_length / 4.0 + float(torsion)))
    needed = float(safety) * max(linear, turning)
    return float(np.clip(needed, gripper.min_force, gripper.max_force))


def gravity_lever(T_frame_grasp: ArrayLike, center_of_mass: ArrayLike, down: ArrayLike) -> float:
    """[m] the lever of an object's weight about a grasp's closing axis: ``|((c - o) x d) . y|``
    for the grasp's centre ``o`` and closing axis ``y`` (its second column), the centre of mass
    ``c`` (3,) and the unit direction of gravity ``d`` (3,), all in one frame."""
    T = np.asarray(T_frame_grasp, dtype=float).reshape(4, 4)
    d = np.asarray(down, dtype=float).reshape(3)
    r = np.asarray(center_of_mass, dtype=float).reshape(3) - T[:3, 3]
    return float(abs(np.cross(r, d / np.linalg.norm(d)) @ T[:3, 1]))


def check_payload(model: ObjectModel, gripper: ParallelJawGripper) -> None:
    """Refuse an object heavier than ``gripper`` holds at its maximum grip force.

    Raises:
        GraspError: ``mass g > 2 mu F_max`` (mu: ``model.physical.friction[0]``); the message
            names the mass, the weight, mu, F_max and the capacity.
    """
    mu = float(model.physical.friction[0])
    why = payload_shortfall(model.physical.mass, mu, gripper.max_force, "F_max")
    if why is not None:
        raise GraspError(
            f"object {model.name!r} is too heavy for the {gripper.name}: {why} (mu = {mu:g}, the "
            f"object's sliding friction; F_max = {gripper.max_force:g} N, the {gripper.name}'s "
            "maximum grip force)"
        )
