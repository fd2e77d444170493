"""Collision-free differential-drive paths for the base around a table: rotate, drive, rotate.

The base turns on the spot and drives straight (forwards or backwards), never sideways. Paths
go through a small visibility graph: start, goal, a staging point on each one's heading line
(so the base can leave and arrive along its own heading where turning on the spot near the
table is not possible) and the four corners of the table grown by the footprint's
circumscribed radius (where turning on the spot is free of the table). The footprint may be
kept inside a rectangular room as well. Every drive is checked as the
exact swept rectangle of the footprint against the table rectangle, every turn by footprint
rectangles at 5 degree steps. Timing: trapezoidal speed profiles under the base's limits.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobigrasp.errors import PlanningError
from mobigrasp.robot.specs import MiR200Spec

__all__ = ["BasePath", "BaseSegment", "plan_base_path", "rect_overlap", "trapezoid_duration"]

FloatArray = NDArray[np.float64]


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def rect_overlap(
    c1: ArrayLike, yaw1: float, h1: ArrayLike, c2: ArrayLike, yaw2: float, h2: ArrayLike
) -> bool:
    """True when two oriented rectangles (centre (2,), yaw, half sizes (2,)) overlap (SAT)."""
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    h1, h2 = np.asarray(h1, float), np.asarray(h2, float)
    R1 = np.array([[np.cos(yaw1), -np.sin(yaw1)], [np.sin(yaw1), np.cos(yaw1)]])
    R2 = np.array([[np.cos(yaw2), -np.sin(yaw2)], [np.sin(yaw2), np.cos(yaw2)]])
    d = c2 - c1
    for axis in (*R1.T, *R2.T):
        r1 = np.abs(R1.T @ axis) @ h1
        r2 = np.abs(R2.T @ axis) @ h2
        if abs(d @ axis) > r1 + r2:
            return False
    return True


def trapezoid_duration(distance: float, v_max: float, a_max: float) -> tuple[float, float]:
    """Rest-to-rest time [s] and peak speed for ``distance`` under speed and accel limits."""
    d = abs(distance)
    if d == 0.0:
        return 0.0, 0.0
    if d <= v_max**2 / a_max:  # triangle profile
        v = float(np.sqrt(d * a_max))
        return 2.0 * v / a_max, v
    return d / v_max + v_max / a_max, v_max


@dataclass(frozen=True)
class BaseSegment:
    """One motion of the base: ``kind`` ``rotate`` or ``drive``.

    Attributes:
        start, end: (x [m], y [m], yaw [rad]) in the world frame.
        amount: rotation [rad] (signed) or drive distance [m] (signed: < 0 is backwards).
        duration: [s]; peak: peak yaw rate [rad/s] or speed [m/s].
    """

    kind: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    amount: float
    duration: float
    peak: float


@dataclass(frozen=True)
class BasePath:
    """A rotate/drive sequence; ``distance`` [m] driven, ``rotation`` [rad] turned in total."""

    segments: tuple[BaseSegment, ...]

    @property
    def distance(self) -> float:
        return float(sum(abs(s.amount) for s in self.segments if s.kind == "drive"))

    @property
    def rotation(self) -> float:
        return float(sum(abs(s.amount) for s in self.segments if s.kind == "rotate"))

    @property
    def duration(self) -> float:
        return float(sum(s.duration for s in self.segments))

    @property
    def waypoints(self) -> FloatArray:
        """(K, 3) poses (x, y, yaw) at the segment ends, the start first."""
        if not self.segments:
            return np.zeros((0, 3))
        return np.array([self.segments[0].start] + [s.end for s in self.segments])


def _rect_inside(
    c: FloatArray, yaw: float, h: FloatArray, room: tuple[float, float, float, float]
) -> bool:
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    corners = c + (np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * h) @ R.T
    x0, x1, y0, y1 = room
    return bool(
        np.all(
            (corners[:, 0] >= x0)
            & (corners[:, 0] <= x1)
            & (corners[:, 1] >= y0)
            & (corners[:, 1] <= y1)
        )
    )


class _Checker:
    def __init__(
        self,
        table_c: FloatArray,
        table_yaw: float,
        table_h: FloatArray,
        base: MiR200Spec,
        margin: float,
        room: tuple[float, float, float, float] | None = None,
    ) -> None:
        self.c, self.yaw, self.h = table_c, table_yaw, table_h + margin
        self.fh = np.array([base.length / 2.0, base.width / 2.0])
        self.room = room

    def pose_free(self, p: FloatArray, yaw: float) -> bool:
        if self.room is not None and not _rect_inside(p, yaw, self.fh, self.room):
            return False
        return not rect_overlap(p, yaw, self.fh, self.c, self.yaw, self.h)

    def turn_free(self, p: FloatArray, yaw0: float, yaw1: float) -> bool:
        d = _wrap(yaw1 - yaw0)
        n = max(2, int(np.ceil(abs(d) / np.radians(5.0))) + 1)
        return all(self.pose_free(p, yaw0 + t * d) for t in np.linspace(0.0, 1.0, n))

    def drive_free(self, p: FloatArray, q: FloatArray) -> bool:
        v = q - p
        L = float(np.linalg.norm(v))
        if L < 1e-9:
            return True
        yaw = float(np.arctan2(v[1], v[0]))
        half = np.array([L / 2.0 + self.fh[0], self.fh[1]])
        mid = (p + q) / 2.0
        if self.room is not None and not _rect_inside(mid, yaw, half, self.room):
            return False
        return not rect_overlap(mid, yaw, half, self.c, self.yaw, self.h)


def _heading_for(p: FloatArray, q: FloatArray, yaw_now: float) -> tuple[float, float]:
    """Drive heading (forward or backwards, whichever turns less) and signed distance."""
    v = q - p
    fwd = float(np.arctan2(v[1], v[0]))
    L = float(np.linalg.norm(v))
    if abs(_wrap(fwd - yaw_now)) <= abs(_wrap(fwd + np.pi - yaw_now)):
        return fwd, L
    return _wrap(fwd + np.pi), -L


def plan_base_path(
    start: ArrayLike,
    goal: ArrayLike,
    table_center: ArrayLike,
    table_yaw: float,
    table_half: ArrayLike,
    base: MiR200Spec | None = None,
    *,
    margin: float = 0.05,
    w_rotation: float = 0.2,
    room: tuple[float, float, float, float] | None = None,
) -> BasePath:
    """Shortest rotate-drive-rotate path around one table (world frame, planar).

    Args:
        start, goal: (x [m], y [m], yaw [rad]).
        table_center: (2,) [m]; table_yaw [rad]; table_half: (2,) half sizes [m].
        margin: clearance kept from the table [m].
        w_rotation: cost per radian turned, in metres (turns are not free).
        room: (x_min, x_max, y_min, y_max) [m] the footprint must stay in, or None.

    Raises:
        PlanningError: start or goal collide with the table, or no path is found.
    """
    b = base or MiR200Spec()
    s = np.asarray(start, dtype=float).reshape(3)
    g = np.asarray(goal, dtype=float).reshape(3)
    tc = np.asarray(table_center, dtype=float).reshape(2)
    th = np.asarray(table_half, dtype=float).reshape(2)
    chk = _Checker(tc, float(table_yaw), th, b, margin, room)
    for name, p in (("start", s), ("goal", g)):
        if not chk.pose_free(p[:2], float(p[2])):
            raise PlanningError(
                f"base {name} pose {np.round(p, 3)} overlaps the table or leaves the room"
            )
    if np.linalg.norm(g[:2] - s[:2]) < 1e-6:
        d = _wrap(g[2] - s[2])
        if abs(d) < 1e-9:
            return BasePath(())
        if not chk.turn_free(s[:2], s[2], g[2]):
            raise PlanningError("the base cannot turn on the spot here without touching the table")
        t, pk = trapezoid_duration(d, b.omega_max, b.alpha_max)
        return BasePath((BaseSegment("rotate", tuple(s), tuple(g), d, t, pk),))  # type: ignore[arg-type]
    R = float(np.hypot(*chk.fh)) + margin + 1e-3
    Rt = np.array([[np.cos(table_yaw), -np.sin(table_yaw)], [np.sin(table_yaw), np.cos(table_yaw)]])
    corners = [
        tc + Rt @ (np.array(sg) * (th + margin + R)) for sg in ((1, 1), (-1, 1), (-1, -1), (1, -1))
    ]

    def staging(p: FloatArray) -> list[FloatArray]:
        # only where the base cannot turn freely on the spot (turns at graph nodes are not
        # costed, so a free-turning start or goal must not get a detour through one)
        if chk.turn_free(p[:2], p[2], p[2] + np.pi) and chk.turn_free(p[:2], p[2], p[2] - np.pi):
            return []
        out = []
        h = np.array([np.cos(p[2]), np.sin(p[2])])
        for sign in (1.0, -1.0):
            for k in np.arange(0.1, 3.01, 0.1):
                q = p[:2] + sign * k * h
                if chk.turn_free(q, p[2], p[2] + np.pi) and chk.turn_free(q, p[2], p[2] - np.pi):
                    if chk.drive_free(p[:2], q):
                        out.append(q)
                    break
        return out

    nodes: list[FloatArray] = [s[:2], g[:2], *corners, *staging(s), *staging(g)]
    n = len(nodes)

    chosen_heading: dict[tuple[int, int], float] = {}

    def edge_cost(i: int, j: int) -> float | None:
        p, q = nodes[i], nodes[j]
        if not chk.drive_free(p, q):
            return None
        L = float(np.linalg.norm(q - p))
        fwd = float(np.arctan2(*(q - p)[::-1]))
        best: float | None = None
        for h in (fwd, _wrap(fwd + np.pi)):
            cost = L
            if i == 0:  # leaving the start: turn there first
                if not chk.turn_free(p, s[2], h):
                    continue
                cost += w_rotation * abs(_wrap(h - s[2]))
            if j == 1:  # arriving at the goal: turn there last
                if not chk.turn_free(q, h, g[2]):
                    continue
                cost += w_rotation * abs(_wrap(g[2] - h))
            if best is None or cost < best:
                best = cost
                chosen_heading[(i, j)] = h
        return best

    dist = np.full(n, np.inf)
    prev = np.full(n, -1)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d0, i = heapq.heappop(heap)
        if d0 > dist[i] or i == 1:
            continue
        for j in range(n):
            if j == i or j == 0:
                continue
            c = edge_cost(i, j)
            if c is not None and d0 + c < dist[j]:
                dist[j], prev[j] = d0 + c, i
                heapq.heappush(heap, (d0 + c, j))
    if not np.isfinite(dist[1]):
        raise PlanningError(
            f"no collision-free base path from {np.round(s, 3)} to "
            f"{np.round(g, 3)} around the table"
        )
    order = [1]
    while order[-1] != 0:
        order.append(int(prev[order[-1]]))
    segments: list[BaseSegment] = []
    yaw = float(s[2])
    ids = list(reversed(order))
    for i, j in itertools.pairwise(ids):
        p, q = nodes[i], nodes[j]
        if i == 0 or j == 1:
            h = chosen_heading[(i, j)]
            fwd = float(np.arctan2(*(q - p)[::-1]))
            L = float(np.linalg.norm(q - p)) * (1.0 if abs(_wrap(h - fwd)) < 1e-6 else -1.0)
        else:
            h, L = _heading_for(p, q, yaw)
        dy = _wrap(h - yaw)
        if abs(dy) > 1e-9:
            t, pk = trapezoid_duration(dy, b.omega_max, b.alpha_max)
            segments.append(BaseSegment("rotate", (p[0], p[1], yaw), (p[0], p[1], h), dy, t, pk))
        t, pk = trapezoid_duration(L, b.v_max, b.a_max)
        segments.append(BaseSegment("drive", (p[0], p[1], h), (q[0], q[1], h), L, t, pk))
        yaw = h
    dy = _wrap(float(g[2]) - yaw)
    if abs(dy) > 1e-9:
        t, pk = trapezoid_duration(dy, b.omega_max, b.alpha_max)
        segments.append(BaseSegment("rotate", (g[0], g[1], yaw), (g[0], g[1], g[2]), dy, t, pk))
    return BasePath(tuple(segments))
