"""Grasp generation on a complete object model ("our own GPD"), and in parallel over objects.

:func:`generate_grasps` samples seed points on the model's surface cloud, builds GPD's local
reference frames there, tries ``num_closing x num_orientations`` hand rotations and
``num_depths`` depths per seed (:mod:`mobigrasp.grasping.local_frames`), checks and scores each
hand with :func:`mobigrasp.grasping.hand_search.evaluate_hands`, and keeps the ``num_selected``
best after non-maximum suppression in pose space. See docs/grasping.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from mobigrasp.errors import GraspError
from mobigrasp.grasping.grasp_config import GraspConfig
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.grasping.gripper import ParallelJawGripper
from mobigrasp.grasping.hand_boxes import HAND_PARTS, hand_boxes, hand_lowest
from mobigrasp.grasping.hand_search import HandEvaluation, evaluate_hands
from mobigrasp.grasping.local_frames import hand_rotations, local_frames, voxel_cloud
from mobigrasp.grasping.nms import non_maximum_suppression
from mobigrasp.parallel import Backend, run_jobs

if TYPE_CHECKING:  # grasping works on any model with points, normals and a mesh
    from mobigrasp.objects.model import ObjectModel

__all__ = [
    "generate_grasps",
    "generate_grasps_many",
    "sweep_clear",
    "usable_at_rest",
    "working_cloud",
]


def _max_gap(gripper: ParallelJawGripper) -> float:
    """[m] the largest hole in the cloud the finger and palm box tests can trust: half the
    smallest finger dimension, so no finger box fits through the surface between points."""
    return 0.5 * min(gripper.finger_thickness, gripper.pad_length, gripper.finger_height)


def _mesh(model: ObjectModel) -> Any:
    import trimesh

    return trimesh.Trimesh(np.array(model.vertices), np.array(model.faces), process=False)


def _cloud_gap(model: ObjectModel, P: NDArray[np.float64], seed: int) -> float:
    """[m] 95th percentile distance from the surface to the nearest cloud point: from mesh
    samples when the model has faces, else from the cloud's own nearest-neighbour spacing."""
    if len(P) < 2:
        return float("inf")
    tree = cKDTree(P)
    if len(model.faces):
        import trimesh

        samples, _ = trimesh.sample.sample_surface(_mesh(model), 3000, seed=seed)
        return float(np.percentile(tree.query(samples)[0], 95))
    return float(np.percentile(tree.query(P, k=2)[0][:, 1], 95)) / 2.0


def _densify(model: ObjectModel, spacing: float, seed: int) -> tuple[NDArray, NDArray]:
    """Extra surface points from the model's mesh; normals take the sign of the nearest cloud
    normal, so they stay outward as the model's cloud has them."""
    import trimesh

    mesh = _mesh(model)
    count = int(min(200_000, max(1000, 2.0 * mesh.area / spacing**2)))
    pts, face = trimesh.sample.sample_surface(mesh, count, seed=seed)
    nrm = np.asarray(mesh.face_normals[face], dtype=float)
    _, near = cKDTree(model.points).query(pts)
    nrm *= np.where(np.sum(nrm * model.normals[near], axis=1) < 0, -1.0, 1.0)[:, None]
    return np.asarray(pts, dtype=float), nrm


def working_cloud(
    model: ObjectModel, gripper: ParallelJawGripper, config: GraspConfig, seed: int = 0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The voxel-averaged cloud the hand search runs on: (M, 3) points [m], (M, 3) normals.

    The model's cloud is densified from its mesh when it leaves holes a finger could slip
    through; such a cloud without a mesh is refused.
    """
    pts, nrm = np.asarray(model.points, dtype=float), np.asarray(model.normals, dtype=float)
    P, N = voxel_cloud(pts, nrm, config.voxel_size)
    limit = _max_gap(gripper)
    gap = _cloud_gap(model, P, seed)
    if gap > limit:
        if len(model.faces) == 0:
            raise GraspError(
                f"object '{model.name}': surface cloud too sparse for the {gripper.name} "
                f"(holes of {gap * 1e3:.1f} mm, at most {limit * 1e3:.1f} mm allowed); "
                "resample the surface more densely"
            )
        extra_p, extra_n = _densify(model, min(limit, config.voxel_size) / 2.0, seed)
        P, N = voxel_cloud(np.vstack([pts, extra_p]), np.vstack([nrm, extra_n]), config.voxel_size)
    return P, N


def _explain(
    model: ObjectModel, gripper: ParallelJawGripper, cfg: GraspConfig, ev: HandEvaluation
) -> str:
    c = ev.counts
    tried = (
        f"({c['tried']} hands tried: {c['no_points']} with under {cfg.min_points} points between "
        f"the pads, {c['not_antipodal']} not antipodal, {c['too_wide']} too wide, "
        f"{c['collision']} colliding)"
    )
    stroke = gripper.max_width - cfg.clearance
    if np.isfinite(ev.min_antipodal_width) and ev.min_antipodal_width > stroke:
        return (
            f"object '{model.name}' is {ev.min_antipodal_width:.2f} m wide or more wherever it "
            f"can be held antipodally: wider than the {gripper.name} stroke "
            f"{gripper.max_width:.2f} m (less {cfg.clearance} m clearance); use a gripper with a "
            f"wider stroke {tried}"
        )
    if c["not_antipodal"] + c["no_points"] == c["tried"]:
        return (
            f"object '{model.name}': no antipodal closing within the friction cone "
            f"(friction {cfg.friction}) {tried}; raise num_samples or friction"
        )
    return (
        f"object '{model.name}': every antipodal closing that fits the {gripper.name} stroke "
        f"collides with the object {tried}; raise num_samples, num_orientations or num_depths"
    )


def generate_grasps(
    model: ObjectModel,
    gripper: ParallelJawGripper,
    config: GraspConfig | None = None,
    *,
    seed: int = 0,
) -> GraspSet:
    """Grasps of ``gripper`` on ``model``, in the object frame, best first.

    Args:
        model: complete object model; its surface cloud (``points``, outward ``normals``) is
            searched, its mesh only fills in a cloud that is too sparse.
        gripper: the hand; its stroke, finger and palm boxes and depth curve are used.
        config: search parameters (``GraspConfig()`` when None).
        seed: seeds every random choice; the same seed gives the same grasps.

    Returns:
        At most ``config.num_selected`` grasps (frame ``object``), sorted by quality, no two
        within the NMS thresholds. ``widths`` is the object width between the pads.

    Raises:
        GraspError: nothing fits (the message says which check stopped every hand).
    """
    cfg = config if config is not None else GraspConfig()
    rng = np.random.default_rng(seed)
    P, N = working_cloud(model, gripper, cfg, seed)
    tree = cKDTree(P)
    seeds = np.sort(rng.choice(len(P), size=min(cfg.num_samples, len(P)), replace=False))
    normal, axis = local_frames(P, N, seeds, cfg.frame_radius, tree=tree)
    R = hand_rotations(normal, axis, cfg.num_closing, cfg.num_orientations)
    per_seed = R.shape[1]
    R = R.reshape(-1, 3, 3)
    origins = np.repeat(P[seeds], per_seed, axis=0)
    rests = _rest_poses(model, cfg)
    if len(rests):
        o_rest, R_rest = _vertical_hands(P, N, rests, gripper, cfg, rng)
        origins, R = np.concatenate([origins, o_rest]), np.concatenate([R, R_rest])
    depths = cfg.depth_step * (1.0 + np.arange(cfg.num_depths, dtype=np.float64))
    if 0.0 < cfg.shallow_depth < depths[0]:
        depths = np.concatenate([[cfg.shallow_depth], depths])
    ev = evaluate_hands(P, N, origins, R, depths, gripper, cfg, rng)
    if ev.counts["valid"] == 0:
        raise GraspError(_explain(model, gripper, cfg, ev))
    ci, di = np.nonzero(ev.valid)
    q = ev.quality[ci, di]
    order = np.lexsort((-di, -q))  # best quality first, deeper first among equals
    ci, di, q = ci[order], di[order], q[order]
    poses = np.zeros((len(ci), 4, 4))
    poses[:, :3, :3] = R[ci]
    poses[:, :3, 3] = ev.centres[ci, di]
    poses[:, 3, 3] = 1.0
    widths = ev.widths[ci, di]
    if len(rests):
        # a grasp the table allows in some resting pose wins its neighbourhood over a
        # better-scored one it does not: the deeper twin of a top-down grasp on a 2 cm tool
        usable = usable_at_rest(poses, widths, gripper, rests, cfg)
        keep = non_maximum_suppression(
            poses,
            q + usable.any(axis=1),
            translation=cfg.nms_translation,
            rotation=cfg.nms_rotation,
        )
        keep = keep[sweep_clear(P, poses[keep], widths[keep], gripper, cfg, tree=tree)]
        keep = keep[_select_for_rests(usable[keep], cfg.num_selected, cfg.rest_grasps)]
        keep = keep[np.argsort(-q[keep], kind="stable")]
    else:
        keep = non_maximum_suppression(
            poses, q, translation=cfg.nms_translation, rotation=cfg.nms_rotation
        )
        keep = keep[sweep_clear(P, poses[keep], widths[keep], gripper, cfg, tree=tree)]
        keep = keep[: cfg.num_selected]
    if len(keep) == 0:
        raise GraspError(
            f"object '{model.name}': every grasp that fits the {gripper.name} stroke would hit "
            "the object with the gripper's linkage while it closes"
        )
    return GraspSet(
        poses[keep],
        widths[keep],
        q[keep],
        np.full(len(keep), np.nan),
        gripper.name,
    )


def sweep_clear(
    points: NDArray[np.float64],
    poses: NDArray[np.float64],
    widths: NDArray[np.float64],
    gripper: ParallelJawGripper,
    config: GraspConfig,
    *,
    tree: cKDTree | None = None,
) -> NDArray[np.bool_]:
    """(N,) whether the hand's brackets and links stay clear of the cloud ``points``
    (M, 3) while it closes: at the opening ``width + sweep_clearance`` (where the approach
    ends), halfway, and at ``width``, the flange held where the approach left it (the RG6's
    fingertips move forward as it closes). The finger boxes are the search's own test
    (:func:`~mobigrasp.grasping.hand_search.evaluate_hands`); the links sweep inwards, and on
    a concave object (a drill's grip under its body) they meet what the fingers miss. Boxes
    are shrunk by ``collision_margin`` / 2: a point on a face is a touch, not a collision."""
    n = len(poses)
    ok = np.ones(n, dtype=bool)
    if n == 0 or gripper.link_length == 0.0:  # a rigid hand has no linkage to sweep
        return ok
    # the body does not move while the hand closes: the search's palm test covers it
    parts = [k for k, part in enumerate(HAND_PARTS) if part in ("bracket", "linkage")]
    P = np.asarray(points, dtype=float)
    tree = tree if tree is not None else cKDTree(P)
    w = np.asarray(widths, dtype=float)
    w_open = np.clip(w + config.sweep_clearance, gripper.min_width, gripper.max_width)
    boxes = []
    for frac in (0.0, 0.5, 1.0):
        opening = w_open + frac * (np.clip(w, gripper.min_width, gripper.max_width) - w_open)
        G = gripper.closed_frames(poses, w_open, opening)
        c, R, h = hand_boxes(gripper, G, opening)
        boxes.append((c[:, parts], R[:, parts], h[:, parts] - config.collision_margin / 2.0))
    c = np.concatenate([b[0] for b in boxes], axis=1)  # (N, 3 * parts, 3)
    R = np.concatenate([b[1] for b in boxes], axis=1)
    h = np.concatenate([b[2] for b in boxes], axis=1)
    # only the cloud points near a box can be in it: one ball per hand, then exact tests
    centre = c.mean(axis=1)
    radius = np.max(np.linalg.norm(c - centre[:, None], axis=2) + np.linalg.norm(h, axis=2), 1)
    near = tree.query_ball_point(centre, radius)
    for i, idx in enumerate(near):
        if not idx:
            continue
        loc = np.einsum("pji,pmj->pmi", R[i], P[idx][None] - c[i][:, None, :])
        ok[i] = not np.any(np.all(np.abs(loc) <= h[i][:, None, :], axis=-1))
    return ok


def _rest_poses(model: ObjectModel, cfg: GraspConfig) -> NDArray[np.float64]:
    """(K, 4, 4) T_rest_object of the model's resting poses at least ``rest_min_prob`` likely,
    and the pose as modelled; none without a mesh (a partial cloud) or with ``rest_grasps = 0``."""
    if cfg.rest_grasps == 0 or len(model.faces) == 0:
        return np.zeros((0, 4, 4))
    rest = model.rest_poses()
    T = np.asarray(rest.T[rest.prob >= cfg.rest_min_prob], dtype=float)
    # the pose as modelled (upright, the thesis' protocol) always counts, likely or not
    upright = np.eye(4)
    upright[2, 3] = -float(np.min(np.asarray(model.vertices)[:, 2]))
    if not np.any(np.einsum("kij,ij->k", T[:, :3, :3], upright[:3, :3]) > 3.0 - 1e-3):
        T = np.concatenate([upright[None], T])
    return T


def _vertical_hands(
    P: NDArray[np.float64],
    N: NDArray[np.float64],
    T_rest_object: NDArray[np.float64],
    gripper: ParallelJawGripper,
    cfg: GraspConfig,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hands straight down onto the object in each resting pose: (C, 3) origins and (C, 3, 3)
    rotations, object frame. Seeds are ``rest_seeds`` cloud points facing up in that pose;
    each gets ``rest_closing`` closing directions about the vertical. The surface's own
    frames tilt the approach near edges, and on an object a couple of centimetres tall a tilt
    of a few degrees puts a fingertip into the table."""
    origins, rots = [], []
    psi = np.arange(cfg.rest_closing) * np.pi / max(cfg.rest_closing, 1)
    for T in T_rest_object:
        up = T[2, :3]  # the plane's z in the object frame
        top = np.flatnonzero(N @ up > 0.7)
        if len(top) == 0:
            continue
        pick = np.sort(rng.choice(top, size=min(cfg.rest_seeds, len(top)), replace=False))
        # on a low object the first depth would put the fingertips into the table: start the
        # line higher, so that the shallowest centre leaves them table_clearance + 2 mm
        # above it (the closing moves them forward, see usable_at_rest)
        height = P[pick] @ up + T[2, 3]
        lowest = cfg.table_clearance + 0.002 + gripper.pad_length / 2.0 + cfg.shallow_depth
        o = P[pick] + np.maximum(0.0, lowest - height)[:, None] * up
        x = -up
        a = np.cross(x, [1.0, 0.0, 0.0] if abs(x[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(x, a)
        z = np.cos(psi)[:, None] * a + np.sin(psi)[:, None] * b  # hand axes (J, 3)
        y = np.cross(z, x)
        R = np.stack([np.broadcast_to(x, z.shape), y, z], axis=-1)  # (J, 3, 3) columns
        origins.append(np.repeat(o, len(R), axis=0))
        rots.append(np.tile(R, (len(pick), 1, 1)))
    if not origins:
        return np.zeros((0, 3)), np.zeros((0, 3, 3))
    return np.concatenate(origins), np.concatenate(rots)


def usable_at_rest(
    poses: NDArray[np.float64],
    widths: NDArray[np.float64],
    gripper: ParallelJawGripper,
    T_rest_object: NDArray[np.float64],
    config: GraspConfig,
    closed_widths: NDArray[np.float64] | None = None,
) -> NDArray[np.bool_]:
    """(N, K) whether grasp n (object frame) can be used with the object in resting pose k:
    the hand open to ``width + clearance``, and closed to ``width`` (or ``closed_widths``)
    with the flange where it was, keeps every box ``table_clearance`` above the plane, and its
    approach is no steeper upwards than ``rest_max_approach_z``."""
    n, k = len(poses), len(T_rest_object)
    if n == 0 or k == 0:
        return np.zeros((n, k), dtype=bool)
    opening = np.clip(widths + config.clearance, gripper.min_width, gripper.max_width)
    closed = np.clip(
        widths if closed_widths is None else closed_widths, gripper.min_width, gripper.max_width
    )
    G = np.einsum("kij,njl->knil", T_rest_object, poses).reshape(-1, 4, 4)
    # closing, the RG6's fingertips move forward: the flange stays, the centre goes deeper
    G_closed = gripper.closed_frames(G, np.tile(opening, k), np.tile(closed, k))
    low = np.minimum(
        hand_lowest(gripper, G, np.tile(opening, k)),
        hand_lowest(gripper, G_closed, np.tile(closed, k)),
    ).reshape(k, n)
    up = G[:, 2, 0].reshape(k, n)
    return ((low >= config.table_clearance) & (up <= config.rest_max_approach_z)).T


def _select_for_rests(usable: NDArray[np.bool_], total: int, per_rest: int) -> NDArray[np.int64]:
    """Rows of ``usable`` (N, K), best first, to keep: first, in order, each grasp that some
    resting pose still needs (fewer than ``per_rest`` kept for it), then the first of the rest
    that are usable in some pose, then any, up to ``total``; in their original order."""
    n = len(usable)
    chosen = np.zeros(n, dtype=bool)
    need = np.full(usable.shape[1], per_rest)
    for i in range(n):
        if chosen.sum() >= total or not need.any():
            break
        if np.any(usable[i] & (need > 0)):
            chosen[i] = True
            need -= usable[i]
    for pool in (usable.any(axis=1), np.ones(n, dtype=bool)):
        free = np.flatnonzero(pool & ~chosen)[: max(0, total - int(chosen.sum()))]
        chosen[free] = True
    return np.flatnonzero(chosen)


def _generate_job(
    model: ObjectModel, gripper: ParallelJawGripper, config: GraspConfig, seed: int
) -> GraspSet:
    return generate_grasps(model, gripper, config, seed=seed)


def generate_grasps_many(
    models: Sequence[ObjectModel],
    gripper: ParallelJawGripper,
    config: GraspConfig | None = None,
    seeds: Sequence[int] | None = None,
    *,
    backend: Backend = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    progress: bool = False,
) -> list[GraspSet]:
    """:func:`generate_grasps` for each model, in parallel (process pool or Ray).

    Args:
        seeds: one seed per model (``0, 1, ...`` when None). The same seeds give the same grasps
            on every backend.
        backend, workers, ray_address: see :func:`mobigrasp.parallel.run_jobs`.

    Returns:
        One GraspSet per model, in the order of ``models``.
    """
    cfg = config if config is not None else GraspConfig()
    seed_list = list(range(len(models))) if seeds is None else [int(s) for s in seeds]
    if len(seed_list) != len(models):
        raise GraspError(f"got {len(models)} models but {len(seed_list)} seeds; give one each")
    jobs = [(m, gripper, cfg, s) for m, s in zip(models, seed_list)]
    return run_jobs(
        _generate_job,
        jobs,
        backend=backend,
        workers=workers,
        ray_address=ray_address,
        desc="grasps",
        progress=progress,
    )
