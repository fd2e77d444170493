"""Grasps on an object seen once: the hand search on a partial camera cloud, with the space the
camera could not see counted as occupied.

An object that identification calls ``unknown`` has no model and no pose, only the cloud of its
segment. :func:`partial_grasps` runs the project's hand search on it
(:func:`~mobigrasp.grasping.hand_search.evaluate_hands`, seeded as on a complete model, with the
straight-down hands of a low object, :mod:`mobigrasp.grasping.generate`) in the camera frame:

1. the points on or below the support plane are dropped; the normals are estimated with Open3D
   and turned towards the camera (or the given ones are turned so);
2. the cloud is voxel-averaged, as the complete search's working cloud;
3. **the unseen volume**: each observed point is extruded along its camera ray, away from the
   camera, down to the support plane or ``unseen_depth``, whichever comes first. What lies
   behind the observed surface may be object; these samples are obstacles for the collision
   checks only (never contacts);
3b. **the mirror completion** (``completion = "mirror"``, :mod:`~mobigrasp.grasping.completion`):
   the cloud is mirrored about the deepest vertical plane the depth image does not contradict;
   the mirrored points are contacts and obstacles, and the unseen volume is kept only over the
   completed top-view footprint (the rest is the table's shadow). No consistent plane: no
   completion;
4. the hands that pass the search (contacts, antipodality, stroke, the observed cloud's
   collisions, with the RG6's width-dependent depth) must also keep clear of the unseen volume:
   the finger and body boxes along the straight approach (from ``approach_distance`` back to the
   grasp, open to ``width + sweep_clearance``), the fingers' sweep while they close (beyond the
   contacts by more than ``contact_tolerance``), and the linkage while it closes
   (:func:`~mobigrasp.grasping.generate.sweep_clear`);
5. every box of the hand stays above the support plane, open and closed, also to
   ``width_uncertainty`` under the estimated width (the narrower the RG6 closes, the further
   its fingertips move forward), and the approach is not steeply upwards
   (:func:`~mobigrasp.grasping.generate.usable_at_rest` with the plane as the one resting
   pose); NMS keeps the best.

So, without a completion, a grasp whose second contact the camera did not see is refused:
its finger would have to sweep through the unseen volume. See docs/grasping.md, "Grasps on
unknown objects".
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from mobigrasp.config import bounds, choices, validate
from mobigrasp.errors import GraspError
from mobigrasp.grasping.completion import (
    Completion,
    DepthView,
    MirrorConfig,
    complete_mirror,
    inside_footprint,
    rendered_view,
)
from mobigrasp.grasping.generate import _vertical_hands, sweep_clear, usable_at_rest
from mobigrasp.grasping.grasp_config import GraspConfig
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.grasping.gripper import ParallelJawGripper, rg6
from mobigrasp.grasping.hand_search import evaluate_hands
from mobigrasp.grasping.local_frames import hand_rotations, local_frames, voxel_cloud
from mobigrasp.grasping.nms import non_maximum_suppression
from mobigrasp.grasping.unseen import clear_of, support_plane_unit, unseen_volume

__all__ = [
    "Completion",
    "DepthView",
    "MirrorConfig",
    "PartialCloudError",
    "PartialGraspConfig",
    "PartialSearch",
    "TooFewPointsError",
    "estimate_normals",
    "partial_grasps",
    "plane_frame",
    "search_partial",
    "unseen_volume",
]

FloatArray = NDArray[np.float64]


class PartialCloudError(GraspError, ValueError):
    """The partial cloud, its normals, the camera origin or the support plane is unusable."""


class TooFewPointsError(PartialCloudError):
    """Too few observed points above the support plane to search grasps on."""


def _search_default() -> GraspConfig:
    return GraspConfig(num_samples=300, num_selected=100)


@dataclass(frozen=True, kw_only=True)
class PartialGraspConfig:
    """Settings of the search on a partial cloud (SI units).

    Attributes:
        search: the hand search's own settings (:class:`GraspConfig`: seeds, orientations,
            depths, friction, clearances, quality, NMS, table clearance); ``rest_seeds`` and
            ``rest_closing`` seed the straight-down hands.
        min_points: observed points above the plane at the least.
        min_height: [m] points less than this above the support plane are the support's.
        normal_radius, normal_neighbours: the Open3D normal estimate's neighbourhood.
        unseen_depth: [m] the longest extrusion behind an observed point along its ray (the
            plane ends it first where it is nearer).
        unseen_step: [m] spacing of the unseen samples along each ray, and their voxel.
        width_uncertainty: [m] how much narrower than its estimated width the object may be
            (the completion's plane errs deep by up to about 2 cm): the hand closed that much
            further must keep above the plane too.
        approach_distance: [m] the straight approach's length (the pipeline's pre-grasp
            distance): the open hand's fingers and body sweep it.
        completion: ``mirror`` completes the hidden side by the most consistent vertical
            mirror plane (:mod:`~mobigrasp.grasping.completion`), and keeps the unseen volume
            only over the completed footprint; ``none`` searches the observed cloud alone with
            all of the unseen volume.
        mirror: the mirror completion's settings (:class:`MirrorConfig`).
    """

    search: GraspConfig = field(default_factory=_search_default)
    min_points: int = field(default=30, metadata=bounds(3, 1_000_000))
    min_height: float = field(default=0.004, metadata=bounds(0.0, 0.1))
    normal_radius: float = field(default=0.015, metadata=bounds(1e-3, 0.2))
    normal_neighbours: int = field(default=30, metadata=bounds(3, 1000))
    unseen_depth: float = field(default=0.30, metadata=bounds(0.0, 2.0))
    unseen_step: float = field(default=0.004, metadata=bounds(5e-4, 0.05))
    approach_distance: float = field(default=0.10, metadata=bounds(0.0, 0.5))
    width_uncertainty: float = field(default=0.02, metadata=bounds(0.0, 0.2))
    completion: Literal["mirror", "none"] = field(
        default="mirror", metadata=choices("mirror", "none")
    )
    mirror: MirrorConfig = field(default_factory=MirrorConfig)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class PartialSearch:
    """What :func:`search_partial` found and worked on, all in the cloud's frame.

    Attributes:
        grasps: the grasps, best first (frame: the cloud's).
        points, normals: (M, 3) the voxel-averaged observed cloud [m] and its unit normals,
            turned towards the camera.
        unseen: (K, 3) [m] samples of the unseen volume behind the observed surface (with a
            completion, those over the completed footprint only).
        counts: hands tried and refused at each check (the search's, then ``table``,
            ``unseen``, ``sweep``), and ``kept``.
        seconds: wall time of the search [s].
        completion: the mirrored side the search also used as contacts and obstacles
            (:class:`Completion`), or None (``completion = "none"``, or no plane consistent).
    """

    grasps: GraspSet
    points: FloatArray
    normals: FloatArray
    unseen: FloatArray
    counts: dict[str, int]
    seconds: float
    completion: Completion | None = None


def plane_frame(plane: tuple[ArrayLike, float]) -> FloatArray:
    """(4, 4) ``T_plane_frame``: the cloud's frame seen from a frame on the support plane whose
    z is the plane's normal (so z of a point there is its height above the plane)."""
    n, d = support_plane_unit(plane)
    x = np.cross([0.0, 1.0, 0.0], n)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross([1.0, 0.0, 0.0], n)
    x /= np.linalg.norm(x)
    A = np.stack([x, np.cross(n, x), n])  # rows: the plane's axes in the cloud's frame
    T = np.eye(4)
    T[:3, :3] = A
    T[:3, 3] = A @ (d * n)  # the plane's point -d n goes to the origin
    return T


def estimate_normals(
    points: ArrayLike, camera_origin: ArrayLike, *, radius: float = 0.015, neighbours: int = 30
) -> FloatArray:
    """(N, 3) unit normals of ``points`` (N, 3) [m] by Open3D's local plane fit (hybrid
    radius / nearest-neighbour search), each turned towards ``camera_origin`` (3,) [m]."""
    import open3d as o3d

    P = np.asarray(points, dtype=float)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=neighbours))
    N = np.asarray(pcd.normals, dtype=float)
    return _towards(P, N, np.asarray(camera_origin, dtype=float))


def _towards(P: FloatArray, N: FloatArray, camera: FloatArray) -> FloatArray:
    flip = np.sum(N * (camera - P), axis=1) < 0.0
    return np.where(flip[:, None], -N, N)


def _observed(
    points: ArrayLike,
    normals: ArrayLike | None,
    camera: FloatArray,
    plane: tuple[FloatArray, float],
    cfg: PartialGraspConfig,
) -> tuple[FloatArray, FloatArray]:
    """The checked cloud above the plane (N, 3) and its normals turned towards the camera."""
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise PartialCloudError(f"the partial cloud must be (N, 3) points [m], got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise PartialCloudError(
            f"the partial cloud has {int(np.sum(~np.all(np.isfinite(P), axis=1)))} non-finite "
            "points; drop pixels without depth first"
        )
    if not np.all(np.isfinite(camera)):
        raise PartialCloudError(f"the camera origin {camera} must be finite (3,) [m]")
    n, d = plane
    if float(camera @ n + d) <= 0.0:
        raise PartialCloudError(
            f"the camera origin {camera} lies {float(camera @ n + d):.3f} m above the support "
            "plane: the plane's normal must point to the camera's side"
        )
    above = P @ n + d > cfg.min_height
    if int(above.sum()) < cfg.min_points:
        raise TooFewPointsError(
            f"the partial cloud has {int(above.sum())} points more than "
            f"{1000 * cfg.min_height:.0f} mm above the support plane (of {len(P)}); at least "
            f"{cfg.min_points} are needed to search grasps"
        )
    if normals is None:
        N = estimate_normals(
            P[above], camera, radius=cfg.normal_radius, neighbours=cfg.normal_neighbours
        )
    else:
        N = np.asarray(normals, dtype=float)
        if N.shape != P.shape or not np.all(np.isfinite(N)):
            raise PartialCloudError(
                f"the normals must be finite and shaped as the points {P.shape}, got {N.shape}"
            )
        N = N[above]
        length = np.linalg.norm(N, axis=1)
        if np.any(length < 1e-9):
            raise PartialCloudError(f"{int(np.sum(length < 1e-9))} normals are zero")
        N = _towards(P[above], N / length[:, None], camera)
    return P[above], N


def _seeded_hands(
    P: FloatArray,
    N: FloatArray,
    T_plane: FloatArray,
    gripper: ParallelJawGripper,
    cfg: GraspConfig,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    """(C, 3) origins and (C, 3, 3) rotations: GPD's hands on ``num_samples`` seeds' local
    frames, and the straight-down hands onto the upward-facing points (the complete search's
    seeding, :func:`~mobigrasp.grasping.generate.generate_grasps`)."""
    tree = cKDTree(P)
    seeds = np.sort(rng.choice(len(P), size=min(cfg.num_samples, len(P)), replace=False))
    normal, axis = local_frames(P, N, seeds, cfg.frame_radius, tree=tree)
    R = hand_rotations(normal, axis, cfg.num_closing, cfg.num_orientations)
    origins = np.repeat(P[seeds], R.shape[1], axis=0)
    R = R.reshape(-1, 3, 3)
    o_down, R_down = _vertical_hands(P, N, T_plane[None], gripper, cfg, rng)
    return np.concatenate([origins, o_down]), np.concatenate([R, R_down])


def search_partial(
    points: ArrayLike,
    plane: tuple[ArrayLike, float],
    *,
    normals: ArrayLike | None = None,
    camera_origin: ArrayLike = (0.0, 0.0, 0.0),
    gripper: ParallelJawGripper | None = None,
    config: PartialGraspConfig | None = None,
    seed: int = 0,
    frame: str = "camera",
    view: DepthView | None = None,
) -> PartialSearch:
    """Grasps on a partial cloud, with the clouds the search worked on (see the module doc).

    Args:
        points: (N, 3) float64 [m], the object's observed points, camera frame (``frame``).
        plane: the support plane ``(normal (3,), offset)``, ``normal . p + offset = 0`` in the
            same frame, the normal towards the camera's side.
        normals: (N, 3) normals of ``points``; estimated with Open3D when None. Either way they
            are turned towards the camera.
        camera_origin: (3,) [m] the camera's optical centre in the same frame (the origin of
            a camera frame).
        gripper: the hand (the RG6 when None): stroke, boxes and width-dependent depth.
        config: the search's settings (:class:`PartialGraspConfig` when None).
        seed: seeds every random choice; the same seed gives the same grasps.
        frame: the name of the cloud's frame, carried by the grasps.
        view: the depth image the cloud came from (:class:`DepthView`, in the cloud's
            frame), for the mirror completion's visibility test; when None, one is rendered
            from the cloud and the support plane (:func:`~mobigrasp.grasping.completion.
            rendered_view`: it knows of no other object that hides the support; its
            silhouettes are the cloud's own, so ``mirror.window`` is taken as 0).

    Raises:
        PartialCloudError: bad shapes, non-finite values, a camera below the plane.
        TooFewPointsError: fewer than ``min_points`` points above the plane.
        GraspError: no grasp passed (the message counts what stopped them).
    """
    import time

    t0 = time.perf_counter()
    cfg = config if config is not None else PartialGraspConfig()
    g = gripper if gripper is not None else rg6()
    s = cfg.search
    camera = np.asarray(camera_origin, dtype=float).reshape(-1)
    if camera.shape != (3,):
        raise PartialCloudError(f"the camera origin must be (3,) [m], got shape {camera.shape}")
    n, d = support_plane_unit(plane)
    P_obs, N_obs = _observed(points, normals, camera, (n, d), cfg)
    P, N = voxel_cloud(P_obs, N_obs, s.voxel_size)
    if len(P) < 3:
        raise TooFewPointsError(
            f"the partial cloud covers {len(P)} voxels of {1000 * s.voxel_size:.0f} mm; at "
            "least 3 are needed"
        )
    unseen = unseen_volume(P, camera, (n, d), depth=cfg.unseen_depth, step=cfg.unseen_step)
    completion = None
    if cfg.completion == "mirror":
        if view is not None:
            completion = complete_mirror(P, N, camera, (n, d), view, cfg.mirror)
        else:  # a rendered view's silhouettes are the cloud's own: nothing to forgive
            seen = rendered_view(P_obs, camera, (n, d))
            completion = complete_mirror(P, N, camera, (n, d), seen, replace(cfg.mirror, window=0))
    if completion is not None:  # contacts on both sides; the shadow beyond is the table's
        P_all = np.vstack([P, completion.points])
        N_all = np.vstack([N, completion.normals])
        unseen = unseen[inside_footprint(unseen, P_all, (n, d), cfg.mirror.footprint_margin)]
    else:
        P_all, N_all = P, N
    T_plane = plane_frame((n, d))
    rng = np.random.default_rng(seed)
    origins, R = _seeded_hands(P_all, N_all, T_plane, g, s, rng)
    depths = s.depth_step * (1.0 + np.arange(s.num_depths, dtype=np.float64))
    if 0.0 < s.shallow_depth < depths[0]:
        depths = np.concatenate([[s.shallow_depth], depths])
    ev = evaluate_hands(P_all, N_all, origins, R, depths, g, s, rng)
    counts = dict(ev.counts)
    ci, di = np.nonzero(ev.valid)
    poses = np.zeros((len(ci), 4, 4))
    poses[:, :3, :3] = R[ci]
    poses[:, :3, 3] = ev.centres[ci, di]
    poses[:, 3, 3] = 1.0
    widths, q = ev.widths[ci, di], ev.quality[ci, di]
    # an unknown object's width is an estimate (a completed side errs wide): closing, the RG6's
    # fingertips move forward the further the narrower it is, so the hand must keep above the
    # table closed to width_uncertainty under the estimate as well
    shut = widths - cfg.width_uncertainty
    ok = usable_at_rest(poses, widths, g, T_plane[None], s, closed_widths=shut)[:, 0]
    counts["table"] = int(np.sum(~ok))
    clear = clear_of(unseen, poses[ok], widths[ok], g, s, cfg.approach_distance)
    counts["unseen"] = int(np.sum(~clear))
    idx = np.flatnonzero(ok)[clear]
    order = idx[np.lexsort((-di[idx], -q[idx]))]  # best first, deeper first among equals
    keep = order[
        non_maximum_suppression(
            poses[order], q[order], translation=s.nms_translation, rotation=s.nms_rotation
        )
    ]
    swept = sweep_clear(np.vstack([P_all, unseen]), poses[keep], widths[keep], g, s)
    counts["sweep"] = int(np.sum(~swept))
    keep = keep[swept][: s.num_selected]
    counts["kept"] = len(keep)
    counts["completed"] = 0 if completion is None else len(completion.points)
    if len(keep) == 0:
        raise GraspError(_explain(counts, g, s, completion, cfg.completion))
    grasps = GraspSet(poses[keep], widths[keep], q[keep], np.full(len(keep), np.nan), g.name, frame)
    return PartialSearch(grasps, P, N, unseen, counts, time.perf_counter() - t0, completion)


def _explain(
    counts: dict[str, int],
    gripper: ParallelJawGripper,
    s: GraspConfig,
    completion: Completion | None,
    mode: str,
) -> str:
    if completion is not None:
        done = (
            f"completed with {len(completion.points)} mirrored points (plane turned "
            f"{completion.angle_deg:.0f} deg, {1000 * completion.depth:.0f} mm behind the "
            "centroid)"
        )
    else:
        done = "not completed" + (": no mirror plane was consistent" if mode == "mirror" else "")
    return (
        f"no {gripper.name} grasp on the partial cloud ({done}): {counts['tried']} hands tried, "
        f"{counts['no_points']} with under {s.min_points} points between the pads, "
        f"{counts['not_antipodal']} not antipodal on the surface, {counts['too_wide']} "
        f"outside the stroke, {counts['collision']} hitting the observed cloud, "
        f"{counts['table']} hitting the support plane, {counts['unseen']} sweeping through the "
        f"volume the camera could not see, {counts['sweep']} whose linkage would hit it while "
        "closing; the camera may see only one side of the object (a second view would help)"
    )


def partial_grasps(
    points: ArrayLike,
    plane: tuple[ArrayLike, float],
    *,
    normals: ArrayLike | None = None,
    camera_origin: ArrayLike = (0.0, 0.0, 0.0),
    gripper: ParallelJawGripper | None = None,
    config: PartialGraspConfig | None = None,
    seed: int = 0,
    frame: str = "camera",
    view: DepthView | None = None,
) -> GraspSet:
    """The grasps of :func:`search_partial` alone: a GraspSet in ``frame``, best first,
    gripper-checked, quality-scored and checked against the support plane."""
    return search_partial(
        points,
        plane,
        normals=normals,
        camera_origin=camera_origin,
        gripper=gripper,
        config=config,
        seed=seed,
        frame=frame,
        view=view,
    ).grasps
