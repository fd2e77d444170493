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
from mobigrasp.grasping.hand_search import HandEvaluation, evaluate_hands
from mobigrasp.grasping.local_frames import hand_rotations, local_frames, voxel_cloud
from mobigrasp.grasping.nms import non_maximum_suppression
from mobigrasp.parallel import Backend, run_jobs

if TYPE_CHECKING:  # grasping works on any model with points, normals and a mesh
    from mobigrasp.objects.model import ObjectModel

__all__ = ["generate_grasps", "generate_grasps_many", "working_cloud"]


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
    depths = cfg.depth_step * (1.0 + np.arange(cfg.num_depths, dtype=np.float64))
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
    keep = non_maximum_suppression(
        poses,
        q,
        translation=cfg.nms_translation,
        rotation=cfg.nms_rotation,
        max_keep=cfg.num_selected,
    )
    return GraspSet(
        poses[keep],
        ev.widths[ci[keep], di[keep]],
        q[keep],
        np.full(len(keep), np.nan),
        gripper.name,
    )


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
