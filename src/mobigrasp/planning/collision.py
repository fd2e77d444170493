"""Collision checks for the hand and arm against the table, the other objects and the robot.

Geometry, all in the mobile base frame (``base``):

- the hand: seven oriented boxes from the gripper's geometry at the commanded width (two finger
  boxes from the palm plane to the fingertip pads, the palm/body box from the flange to the
  palm plane, and the RG6's brackets and parallelogram links, see :func:`hand_boxes`);
- the arm: capsules along the DH frame origins of links 2..6 with the spec's radii (the DH chain
  folds the UR's shoulder and elbow offsets into d4, so the capsules follow the chain, a
  simplification documented in docs/planning.md);
- the scene: the table as a box, the other objects as point clouds, the floor (z = 0) and the
  robot's own base body (a box over the footprint up to the top plate).

Rules: no part of a hand box below the table top plus a small clearance (3 mm) while over the
table's footprint grown by a margin (exact separating-axis tests of the boxes against the table
grown upwards by the clearance, and against that slab): a fingertip may go down to the
clearance, nothing lower; no arm capsule closer to the table box than its radius plus ``margin``
(exact segment-to-box distance); no cloud point
inside a hand box or arm capsule (grown by ``margin``), no capsule inside the table box, the floor
or the robot's base body.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from mobigrasp.config import bounds
from mobigrasp.errors import PlanningError
from mobigrasp.grasping.hand_boxes import HAND_PARTS, box_corners
from mobigrasp.grasping.hand_boxes import hand_boxes as _hand_boxes
from mobigrasp.planning.model import PlanningModel

__all__ = [
    "Box",
    "CollisionConfig",
    "Scene",
    "check_configurations",
    "check_hand_poses",
    "hand_boxes",
    "hand_table_reasons",
    "robot_body_box",
    "segment_box_distance",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Box:
    """An oriented box: pose ``T_frame_box`` (4, 4) [m] of its centre and half extents (3,) [m]."""

    T_frame_box: FloatArray
    half_extents: FloatArray
    frame: str = "base"

    def __post_init__(self) -> None:
        T = np.array(self.T_frame_box, dtype=float, copy=True)
        h = np.array(self.half_extents, dtype=float, copy=True).reshape(-1)
        if T.shape != (4, 4) or h.shape != (3,) or np.any(h <= 0) or not np.all(np.isfinite(T)):
            raise PlanningError(
                f"a Box needs a finite (4, 4) pose and 3 positive half extents, "
                f"got {T.shape} and {h}"
            )
        T.flags.writeable = False
        h.flags.writeable = False
        object.__setattr__(self, "T_frame_box", T)
        object.__setattr__(self, "half_extents", h)

    @classmethod
    def table(
        cls,
        center_xy: ArrayLike,
        size: ArrayLike,
        height: float,
        yaw: float = 0.0,
        frame: str = "world",
    ) -> Box:
        """A table from the floor up: footprint centre (x, y) [m], size (lx, ly) [m], top [m]."""
        c, s = np.cos(yaw), np.sin(yaw)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = [*np.asarray(center_xy, dtype=float).reshape(2), height / 2.0]
        lx, ly = np.asarray(size, dtype=float).reshape(2)
        return cls(T, np.array([lx / 2.0, ly / 2.0, height / 2.0]), frame)

    @property
    def top_z(self) -> float:
        """Highest z of the box [m] in its frame."""
        return float(self.corners()[:, 2].max())

    def corners(self) -> FloatArray:
        """(8, 3) [m] corners in the frame."""
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
        local = signs * self.half_extents
        return local @ self.T_frame_box[:3, :3].T + self.T_frame_box[:3, 3]

    def moved(self, T_new_frame: ArrayLike, frame: str) -> Box:
        """The same box expressed in another frame (``T_new_frame`` maps this frame into it)."""
        return Box(np.asarray(T_new_frame) @ self.T_frame_box, self.half_extents, frame)

    def distance(self, points: ArrayLike) -> FloatArray:
        """Distance [m] from points (..., 3) to the box (0 inside)."""
        p = np.asarray(points, dtype=float)
        local = (p - self.T_frame_box[:3, 3]) @ self.T_frame_box[:3, :3]
        excess = np.maximum(np.abs(local) - self.half_extents, 0.0)
        return np.linalg.norm(excess, axis=-1)


@dataclass(frozen=True)
class Scene:
    """Everything the robot must not hit, in one frame (``base`` for arm planning).

    Attributes:
        table: the support table (or None).
        obstacles: (M, 3) [m] points of the other objects (not the one being grasped).
        frame: the frame of ``table`` and ``obstacles``.
        floor_z: height of the floor in that frame [m] (0 in ``base``).
        robot_body: the mobile base's own body (or None), so the arm does not fold into it.
    """

    table: Box | None = None
    obstacles: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    frame: str = "base"
    floor_z: float = 0.0
    robot_body: Box | None = None

    def __post_init__(self) -> None:
        pts = np.array(self.obstacles, dtype=float, copy=True).reshape(-1, 3)
        if not np.all(np.isfinite(pts)):
            raise PlanningError("Scene.obstacles holds non-finite points; filter NaNs first")
        pts.flags.writeable = False
        object.__setattr__(self, "obstacles", pts)
        for name in ("table", "robot_body"):
            b = getattr(self, name)
            if b is not None and b.frame != self.frame:
                raise PlanningError(
                    f"Scene.{name} is in frame '{b.frame}', scene in '{self.frame}'"
                )

    @cached_property
    def tree(self) -> cKDTree | None:
        return cKDTree(self.obstacles) if len(self.obstacles) else None

    def moved(self, T_new_frame: ArrayLike, frame: str) -> Scene:
        """The scene in another frame; ``T_new_frame`` (4, 4) maps this frame into the new one."""
        T = np.asarray(T_new_frame, dtype=float)
        return Scene(
            table=None if self.table is None else self.table.moved(T, frame),
            obstacles=self.obstacles @ T[:3, :3].T + T[:3, 3],
            frame=frame,
            floor_z=self.floor_z + float(T[2, 3]),
            robot_body=None if self.robot_body is None else self.robot_body.moved(T, frame),
        )


@dataclass(frozen=True)
class CollisionConfig:
    """Clearances [m].

    Attributes:
        margin: grows hand boxes and arm capsules against clouds, floor and robot body, and
            the arm's capsules against the table.
        table_clearance: how far above the table top every part of the hand (its boxes, exactly)
            must stay while over the table; a fingertip may go as low as this.
        table_xy_margin: how far beyond the table's edges "over the table" reaches.
        samples_per_capsule: points per arm capsule checked against floor and body (the table
            check is exact, :func:`segment_box_distance`).
    """

    margin: float = field(default=0.005, metadata=bounds(0.0, 0.1))
    table_clearance: float = field(default=0.003, metadata=bounds(0.0, 0.1))
    table_xy_margin: float = field(default=0.03, metadata=bounds(0.0, 0.5))
    samples_per_capsule: int = field(default=8, metadata=bounds(2, 64))


#: how a hand refused for the table's clearance band (not for hitting the table) is reported
BELOW_TABLE_TOP = "the hand would go below the table top"


def robot_body_box(model: PlanningModel) -> Box:
    """The mobile base's body in its own frame: the footprint up to the top plate."""
    b = model.base
    T = np.eye(4)
    T[2, 3] = b.top_height / 2.0
    return Box(T, np.array([b.length / 2.0, b.width / 2.0, b.top_height / 2.0]), "base")


_FINGERS = [k for k, part in enumerate(HAND_PARTS) if part != "body"]


def hand_boxes(
    model: PlanningModel, T_base_grasp: ArrayLike, width: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The hand of ``model``'s gripper as seven oriented boxes per grasp frame (N, 4, 4), in
    their frame (:func:`mobigrasp.grasping.hand_boxes.hand_boxes`)."""
    return _hand_boxes(model.gripper, T_base_grasp, width)


def _boxes_overlap_box(
    c: FloatArray, R: FloatArray, h: FloatArray, box: Box, margin: float
) -> NDArray[np.bool_]:
    """Separating-axis test of B oriented boxes against one box (grown by margin): (B,)."""
    Rb = box.T_frame_box[:3, :3]
    hb = box.half_extents + margin
    d = c - box.T_frame_box[:3, 3]  # (B, 3)
    axes = [np.broadcast_to(Rb[:, k], c.shape) for k in range(3)]
    axes += [R[:, :, k] for k in range(3)]
    axes += [
        np.cross(R[:, :, i], np.broadcast_to(Rb[:, k], c.shape)) for i in range(3) for k in range(3)
    ]
    separated = np.zeros(len(c), dtype=bool)
    for a in axes:
        norm = np.linalg.norm(a, axis=1)
        valid = norm > 1e-9
        u = a / np.where(valid, norm, 1.0)[:, None]
        ra = np.einsum("bj,bj->b", np.abs(np.einsum("bi,bij->bj", u, R)), h)
        rb = np.abs(u @ Rb) @ hb
        separated |= valid & (np.abs(np.einsum("bi,bi->b", d, u)) > ra + rb)
    return ~separated


def _grown(box: Box, xy: float, top: float) -> Box:
    """``box`` grown by ``xy`` [m] on its four sides (box x, y) and by ``top`` [m] upwards."""
    T = box.T_frame_box.copy()
    T[:3, 3] += T[:3, 2] * (top / 2.0)
    return Box(T, box.half_extents + np.array([xy, xy, top / 2.0]), box.frame)


def segment_box_distance(p0: ArrayLike, p1: ArrayLike, box: Box) -> FloatArray:
    """Exact distance [m] from segments ``p0 -> p1`` (..., 3) [m] to ``box`` (0 when touching).

    The squared distance to a box along a segment, ``f(t) = sum_i max(|x_i(t)| - h_i, 0)^2``
    with ``x(t)`` the point in box coordinates, is convex and piecewise quadratic in t. Its
    minimum over [0, 1] is at an end, at a breakpoint (``x_i = +-h_i``) or at the stationary
    point of the quadratic of one of the 27 (inactive, +face, -face per axis) pieces; all
    those candidates are evaluated and the smallest value is the exact minimum.
    """
    a = np.asarray(p0, dtype=float)
    b = np.asarray(p1, dtype=float)
    R, c, h = box.T_frame_box[:3, :3], box.T_frame_box[:3, 3], box.half_extents
    x0 = (a - c) @ R  # (..., 3)
    dx = (b - a) @ R
    safe = np.where(np.abs(dx) > 1e-15, dx, 1.0)
    brk = np.concatenate([(h - x0) / safe, (-h - x0) / safe], axis=-1)  # (..., 6)
    brk = np.where(np.concatenate([np.abs(dx) > 1e-15] * 2, axis=-1), brk, 0.0)
    # stationary points of every piece: axes i active on face s_i in {0, +1, -1}
    signs = np.array(np.meshgrid([0, 1, -1], [0, 1, -1], [0, 1, -1], indexing="ij"))
    signs = signs.reshape(3, -1).T[1:]  # (26, 3); the all-inactive piece is constant
    act = signs != 0
    off = x0[..., None, :] - signs * h  # (..., 26, 3)
    num = -np.sum(np.where(act, off * dx[..., None, :], 0.0), axis=-1)
    den = np.sum(np.where(act, dx[..., None, :] ** 2, 0.0), axis=-1)
    stat = num / np.where(den > 1e-30, den, 1.0)
    ends = np.zeros((*x0.shape[:-1], 2))
    ends[..., 1] = 1.0
    t = np.clip(np.concatenate([ends, brk, stat], axis=-1), 0.0, 1.0)  # (..., 34)
    x = x0[..., None, :] + t[..., None] * dx[..., None, :]
    excess = np.maximum(np.abs(x) - h, 0.0)
    return np.sqrt(np.min(np.sum(excess**2, axis=-1), axis=-1))


def _points_in_boxes(
    tree: cKDTree, pts: FloatArray, c: FloatArray, R: FloatArray, h: FloatArray, margin: float
) -> NDArray[np.bool_]:
    """True for each box (B,) that holds at least one cloud point (grown by margin)."""
    hit = np.zeros(len(c), dtype=bool)
    near = tree.query_ball_point(c, np.linalg.norm(h, axis=1) + margin)
    for b, idx in enumerate(near):
        if idx:
            local = (pts[idx] - c[b]) @ R[b]
            hit[b] = bool(np.any(np.all(np.abs(local) <= h[b] + margin, axis=1)))
    return hit


def _points_near_segments(
    tree: cKDTree, pts: FloatArray, p0: FloatArray, p1: FloatArray, r: FloatArray
) -> NDArray[np.bool_]:
    """True for each segment (B,) with a cloud point closer than its radius r (B,)."""
    hit = np.zeros(len(p0), dtype=bool)
    mid = (p0 + p1) / 2.0
    near = tree.query_ball_point(mid, np.linalg.norm(p1 - p0, axis=1) / 2.0 + r)
    for b, idx in enumerate(near):
        if idx:
            d = p1[b] - p0[b]
            t = np.clip((pts[idx] - p0[b]) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
            closest = p0[b] + t[:, None] * d
            hit[b] = bool(np.any(np.linalg.norm(pts[idx] - closest, axis=1) < r[b]))
    return hit


def _flag_table(
    reasons: list[str],
    boxes: tuple[FloatArray, FloatArray, FloatArray],
    table: Box,
    cfg: CollisionConfig,
) -> None:
    """Exact separating-axis tests of the hands' boxes (N, 7, ...) against the table (a
    collision), then against the table grown sideways by the xy margin and upwards by the
    clearance; the first reason of each hand into ``reasons``."""
    c, R, h = boxes
    n = len(c)
    cf, Rf, hf = c.reshape(-1, 3), R.reshape(-1, 3, 3), h.reshape(-1, 3)
    hits = _boxes_overlap_box(cf, Rf, hf, table, 0.0)
    _flag(reasons, hits.reshape(n, -1).any(axis=1), "the hand would hit the table")
    low = _boxes_overlap_box(
        cf, Rf, hf, _grown(table, cfg.table_xy_margin, cfg.table_clearance), 0.0
    )
    _flag(
        reasons,
        low.reshape(n, -1).any(axis=1),
        f"{BELOW_TABLE_TOP} + {cfg.table_clearance * 1e3:.0f} mm",
    )


def hand_table_reasons(
    model: PlanningModel,
    T_frame_grasp: ArrayLike,
    width: ArrayLike,
    table: Box,
    config: CollisionConfig | None = None,
) -> list[str]:
    """For each grasp frame (N, 4, 4) [m] at commanded widths (N,) [m], "" or why the hand
    meets the table (``table`` in the grasps' frame, any frame: the test needs no base)."""
    G = np.asarray(T_frame_grasp, dtype=float).reshape(-1, 4, 4)
    w = np.broadcast_to(np.asarray(width, dtype=float).reshape(-1), (len(G),))
    reasons = [""] * len(G)
    _flag_table(reasons, hand_boxes(model, G, w), table, config or CollisionConfig())
    return reasons


def check_hand_poses(
    model: PlanningModel,
    T_base_grasp: ArrayLike,
    width: ArrayLike,
    scene: Scene,
    config: CollisionConfig | None = None,
) -> tuple[NDArray[np.bool_], list[str]]:
    """Collision-check the hand alone at grasp frames (N, 4, 4) [m], commanded widths (N,) [m].

    Returns:
        ok (N,) and, for each pose, "" or the first reason it collides.
    """
    cfg = config or CollisionConfig()
    if scene.frame != "base":
        raise PlanningError(f"collision checks need the scene in frame 'base', got '{scene.frame}'")
    G = np.asarray(T_base_grasp, dtype=float).reshape(-1, 4, 4)
    n = len(G)
    w = np.broadcast_to(np.asarray(width, dtype=float).reshape(-1), (n,))
    reasons = [""] * n
    c, R, h = hand_boxes(model, G, w)
    corners = box_corners(c.reshape(-1, 3), R.reshape(-1, 3, 3), h.reshape(-1, 3)).reshape(n, -1, 3)
    zmin = corners[..., 2].min(axis=1)
    if scene.table is not None:
        _flag_table(reasons, (c, R, h), scene.table, cfg)
    _flag(reasons, zmin < scene.floor_z + cfg.margin, "the hand would hit the floor")
    body = scene.robot_body if scene.robot_body is not None else robot_body_box(model)
    inside = np.any(body.distance(corners) <= cfg.margin, axis=1) | np.any(
        body.distance(c) == 0.0, axis=1
    )
    _flag(reasons, inside, "the hand would hit the robot's own base")
    if scene.tree is not None:
        hit = _points_in_boxes(
            scene.tree,
            scene.obstacles,
            c.reshape(-1, 3),
            R.reshape(-1, 3, 3),
            h.reshape(-1, 3),
            cfg.margin,
        ).reshape(n, len(HAND_PARTS))
        _flag(reasons, hit[:, _FINGERS].any(axis=1), "a finger would hit another object")
        _flag(reasons, hit[:, 2], "the gripper body would hit another object")
    return np.array([r == "" for r in reasons], dtype=bool), reasons


def _flag(reasons: list[str], mask: ArrayLike, why: str) -> None:
    for i in np.nonzero(np.asarray(mask))[0]:
        if not reasons[i]:
            reasons[i] = why


def check_configurations(
    model: PlanningModel,
    q: ArrayLike,
    width: ArrayLike,
    scene: Scene,
    config: CollisionConfig | None = None,
) -> tuple[NDArray[np.bool_], list[str]]:
    """Collision-check arm configurations (N, 6) [rad], hand at commanded widths (N,) [m].

    The hand (as :func:`check_hand_poses`) and the arm's capsules against the table, the
    floor, the robot's own base body and the obstacle cloud, all in the ``base`` frame.

    Returns:
        ok (N,) and, for each configuration, "" or the first reason it collides.
    """
    cfg = config or CollisionConfig()
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    n = len(q)
    w = np.broadcast_to(np.asarray(width, dtype=float).reshape(-1), (n,))
    _, reasons = check_hand_poses(model, model.grasp_frames(q, w), w, scene, cfg)
    P = model.link_points(q)  # (N, 7, 3)
    p0, p1 = P[:, 1:6], P[:, 2:7]  # links 2..6
    radii = np.asarray(model.link_radius[1:])
    t = np.linspace(0.0, 1.0, cfg.samples_per_capsule)
    samples = p0[..., None, :] + t[:, None] * (p1 - p0)[..., None, :]  # (N, 5, S, 3)
    rr = radii[None, :, None]
    if scene.table is not None:
        d_table = segment_box_distance(p0, p1, scene.table)  # (N, 5), exact
        _flag(
            reasons,
            np.any(d_table < radii + cfg.margin, axis=1),
            "the arm would hit the table",
        )
    _flag(
        reasons,
        np.any(samples[..., 2] < scene.floor_z + rr + cfg.margin, axis=(1, 2)),
        "the arm would hit the floor",
    )
    # links 4..6 must stay out of the base body (links 2 and 3 start at the mount)
    body = scene.robot_body if scene.robot_body is not None else robot_body_box(model)
    _flag(
        reasons,
        np.any(body.distance(samples[:, 2:]) < rr[:, 2:] + cfg.margin, axis=(1, 2)),
        "the arm would fold into the robot's own base",
    )
    if scene.tree is not None:
        hit = _points_near_segments(
            scene.tree,
            scene.obstacles,
            p0.reshape(-1, 3),
            p1.reshape(-1, 3),
            np.tile(radii + cfg.margin, n),
        )
        _flag(reasons, hit.reshape(n, 5).any(axis=1), "the arm would hit another object")
    return np.array([r == "" for r in reasons], dtype=bool), reasons
