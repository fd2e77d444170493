"""Evaluate hand poses against a surface cloud: finger placement, collision, antipodality, quality.

A hand candidate is a line origin ``o`` and a rotation ``R = [x y z]`` (approach, closing, hand
axis; the grasp frame of :mod:`mobigrasp.grasping.gripper`), tried at centre depths ``t`` along
``x``. For each (candidate, depth), vectorised over candidates and cloud points:

1. closing region: the points the pads sweep when they close, ``|x - t| <= pad_length / 2`` and
   ``|z| <= finger_height / 2`` (any ``y``); at least ``min_points`` of them;
2. finger placement: the hand slides along ``y`` to centre the fingers on those points; the object
   width ``w`` is their extent in ``y`` and the fingers open to ``w + clearance``, which must fit
   the stroke;
3. collision: no point in the two finger boxes (outside the opening, ``finger_thickness`` thick,
   from the palm plane at ``-finger_depth(opening)`` to the fingertips at ``+pad_length / 2``) or
   in the palm box (``palm_size`` behind the palm plane), each grown by ``collision_margin``;
   and between the fingers behind the pads the object is no wider than at the pads (else the
   fingers would touch it first). The palm plane moves with the opening: the RG6's depth curve
   enters here;
4. antipodality: the contact patch of each pad is the closing-region points within
   ``contact_tolerance`` of the outermost one; the mean outward normal of each patch must lie in
   the friction cone about the pad's pushing direction, and so must the line joining the patch
   centroids (two-contact force closure, Nguyen 1988); at least ``antipodal_share`` of each
   patch's own normals must lie in the cone too (as GPD counts antipodal points), which keeps
   the pads off edges and corners, where a mean normal is meaningless;
5. quality: the fraction of ``num_perturbations`` perturbed closings that stay antipodal with
   both contacts on the pads. Each tilts the closing direction by a Gaussian
   ``perturb_rotation`` and finds the contacts again along it (the patches of the outermost
   points), lowers the friction to ``mu * U(1 - perturb_friction, 1)``, and shifts the hand
   along its approach and hand axis by a Gaussian ``perturb_translation`` (a contact pushed off
   a pad is lost).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mobigrasp.grasping.grasp_config import GraspConfig
from mobigrasp.grasping.gripper import ParallelJawGripper

__all__ = ["HandEvaluation", "evaluate_hands"]

_CHUNK_ELEMENTS = 600_000  # candidates x points per vectorised block


@dataclass(frozen=True)
class HandEvaluation:
    """Results of :func:`evaluate_hands` for C candidates at D depths.

    Attributes:
        valid: (C, D) bool, passed every check.
        centres: (C, D, 3) [m] grasp centres (after the finger placement), object frame.
        widths: (C, D) [m] object width between the pads (NaN where not valid).
        quality: (C, D) in [0, 1] (0 where not valid).
        counts: how many (candidate, depth) pairs were tried and failed at each check, in order
            ``tried``, ``no_points``, ``not_antipodal``, ``too_wide``, ``collision``, ``valid``.
        min_antipodal_width: [m] the narrowest antipodal closing found, stroke ignored (inf if
            none): what to report when nothing fits the gripper.
    """

    valid: NDArray[np.bool_]
    centres: NDArray[np.float64]
    widths: NDArray[np.float64]
    quality: NDArray[np.float64]
    counts: dict[str, int]
    min_antipodal_width: float


def _unit(v: NDArray[np.floating]) -> NDArray[np.floating]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-12)


def _pack_rows(
    mask: NDArray[np.bool_], *arrays: NDArray[np.float32]
) -> tuple[NDArray[np.bool_], list[NDArray[np.float32]]]:
    """The True entries of each row of ``mask`` (V, K) moved to the front: (V, Kt) validity and
    each (V, K, 3) array packed to (V, Kt, 3) (zeros where not valid)."""
    rows, cols = np.nonzero(mask)
    counts = np.bincount(rows, minlength=len(mask))
    kt = max(int(counts.max()) if len(mask) else 0, 1)
    pos = np.arange(len(rows)) - (np.cumsum(counts) - counts)[rows]
    ok = np.zeros((len(mask), kt), dtype=bool)
    ok[rows, pos] = True
    out = []
    for a in arrays:
        b = np.zeros((len(mask), kt, 3), dtype=np.float32)
        b[rows, pos] = a[rows, cols]
        out.append(b)
    return ok, out


def _quality(
    tube: NDArray[np.bool_],
    points: NDArray[np.float32],
    normals: NDArray[np.float32],
    depth: float,
    pad_xz: tuple[float, float],
    config: GraspConfig,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Fraction of perturbed closings that stay antipodal with both contacts on the pads.

    Everything in the hand frames (nominal closing = +y). For each perturbation the closing
    direction is tilted, the contacts are found again as the closing-region points within
    ``contact_tolerance`` of the outermost ones along it (patch centroid and mean normal), the
    friction is lowered and the hand is shifted along x and z before the pad check. A draw holds
    when it passes the antipodal tests of :func:`evaluate_hands` under those changes.

    Args:
        tube: (V, K) closing-region mask over the packed points.
        points, normals: (V, K, 3) packed points (hand frame of the line origin) and normals.
        depth: [m] the centre's x in those frames.
        pad_xz: half pad length and half finger height [m].

    Returns:
        (V,) quality in [0, 1].
    """
    ok_pts, (q, n) = _pack_rows(tube, points, normals)
    v, p = len(q), config.num_perturbations
    y = _unit(np.array([0.0, 1.0, 0.0]) + config.perturb_rotation * rng.standard_normal((v, p, 3)))
    mu = config.friction * (1.0 - config.perturb_friction * rng.random((v, p)))
    shift = config.perturb_translation * rng.standard_normal((v, p, 2))  # hand (x, z) error
    cos_cone = 1.0 / np.sqrt(1.0 + mu**2)
    proj = np.einsum("vkj,vpj->vpk", q, y.astype(np.float32))  # (V, P, Kt)
    hi = np.where(ok_pts[:, None], proj, -np.inf)
    lo = np.where(ok_pts[:, None], proj, np.inf)
    tol = np.float32(config.contact_tolerance)
    right = (hi >= hi.max(axis=2, keepdims=True) - tol).astype(np.float32)
    left = (lo <= lo.min(axis=2, keepdims=True) + tol).astype(np.float32)
    nL = _unit((left @ n).astype(float))  # (V, P, 3)
    nR = _unit((right @ n).astype(float))
    cL = (left @ q).astype(float) / left.sum(axis=2, keepdims=True)
    cR = (right @ q).astype(float) / right.sum(axis=2, keepdims=True)
    u = _unit(cR - cL)
    half = np.asarray(pad_xz)
    on_pad = np.ones((v, p), dtype=bool)
    for c in (cL, cR):
        xz = np.stack([c[..., 0] - depth, c[..., 2]], axis=-1) - shift
        on_pad &= np.all(np.abs(xz) <= half, axis=-1)
    # the share of each patch whose own normals lie in the cone (low on edges and corners)
    ny = np.einsum("vkj,vpj->vpk", n, y.astype(np.float32))  # (V, P, Kt)
    in_cone = ny.astype(float) >= cos_cone[..., None]  # normals along +y: right side
    out_cone = -ny.astype(float) >= cos_cone[..., None]
    share_l = np.sum(left * out_cone, axis=2) / left.sum(axis=2)
    share_r = np.sum(right * in_cone, axis=2) / right.sum(axis=2)
    agree = config.antipodal_share
    ok = (
        on_pad
        & (share_l >= agree)
        & (share_r >= agree)
        & (-np.sum(nL * y, axis=-1) >= cos_cone)
        & (np.sum(nR * y, axis=-1) >= cos_cone)
        & (-np.sum(nL * u, axis=-1) >= cos_cone)
        & (np.sum(nR * u, axis=-1) >= cos_cone)
    )
    return np.asarray(ok.mean(axis=1), dtype=np.float64)


def _slab(
    P: NDArray[np.float32],
    N: NDArray[np.float32],
    O: NDArray[np.float64],
    R: NDArray[np.float64],
    half_z: float,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Points and normals in the hand frames, only those with ``|z| <= half_z``, packed.

    Returns (c, K, 3) positions and (c, K, 3) normals, K the largest count; padding entries sit
    at 1e6 m (finite, so masked sums stay finite) where no box test accepts them.
    """
    c = len(O)
    R32 = R.astype(np.float32)
    off = np.einsum("ck,ckj->cj", O, R).astype(np.float32)  # origins in the hand frames

    def coord(A: NDArray[np.float32], j: int, o: NDArray[np.float32] | float) -> NDArray:
        # (c, M) component j in the hand frames; broadcasting beats a K = 3 GEMM here
        r = R32[:, :, j, None]
        return r[:, 0] * A[:, 0] + r[:, 1] * A[:, 1] + r[:, 2] * A[:, 2] - o

    z = coord(P, 2, off[:, 2, None])
    rows, cols = np.nonzero(np.abs(z) <= half_z)
    counts = np.bincount(rows, minlength=c)
    K = max(int(counts.max()) if c else 0, 1)
    pos = np.arange(len(rows)) - (np.cumsum(counts) - counts)[rows]
    q = np.full((c, K, 3), 1e6, dtype=np.float32)
    n = np.zeros((c, K, 3), dtype=np.float32)
    q[rows, pos, 2] = z[rows, cols]
    for j in (0, 1):
        q[rows, pos, j] = coord(P, j, off[:, j, None])[rows, cols]
    for j in (0, 1, 2):
        n[rows, pos, j] = coord(N, j, 0.0)[rows, cols]
    return q, n


def evaluate_hands(
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    origins: NDArray[np.float64],
    rotations: NDArray[np.float64],
    depths: NDArray[np.float64],
    gripper: ParallelJawGripper,
    config: GraspConfig,
    rng: np.random.Generator,
) -> HandEvaluation:
    """Check C hand candidates at D depths against the cloud (see the module docstring).

    Args:
        points: (M, 3) [m] surface cloud, object frame.
        normals: (M, 3) unit outward normals.
        origins: (C, 3) [m] points the hand moves in from, object frame.
        rotations: (C, 3, 3) ``R_object_grasp`` (columns approach, closing, hand axis).
        depths: (D,) [m] centre offsets along the approach from ``origins``.
        rng: source of the quality perturbations (consumed in a fixed order).
    """
    P32 = np.ascontiguousarray(points, dtype=np.float32)
    N32 = np.ascontiguousarray(normals, dtype=np.float32)
    C, D, M = len(origins), len(depths), len(points)
    valid = np.zeros((C, D), dtype=bool)
    centres = np.zeros((C, D, 3))
    widths = np.full((C, D), np.nan)
    quality = np.zeros((C, D))
    counts = dict.fromkeys(("tried", "no_points", "not_antipodal", "too_wide", "collision"), 0)
    min_anti = np.inf

    half_pad = gripper.pad_length / 2.0
    half_h = gripper.finger_height / 2.0
    palm_x, palm_y, palm_z = gripper.palm_size
    thick = gripper.finger_thickness
    cos0 = config.cone_cos
    tol = config.contact_tolerance
    m = np.float32(config.collision_margin)
    step = max(1, _CHUNK_ELEMENTS // max(M, 1))
    for start in range(0, C, step):
        R = np.asarray(rotations[start : start + step], dtype=float)
        O = np.asarray(origins[start : start + step], dtype=float)
        Q, NQ = _slab(P32, N32, O, R, max(half_h, palm_z / 2.0) + float(m))
        x, y, z = Q[..., 0], Q[..., 1], Q[..., 2]
        az = np.abs(z)
        zf = az <= half_h
        zm = az <= half_h + m
        zpm = az <= palm_z / 2.0 + m
        for k, t in enumerate(np.asarray(depths, dtype=float)):
            xt = x - np.float32(t)
            tube = zf & (np.abs(xt) <= half_pad)
            n_in = tube.sum(axis=1)
            counts["tried"] += len(n_in)
            has = np.flatnonzero(n_in >= config.min_points)
            counts["no_points"] += len(n_in) - len(has)
            if len(has) == 0:
                continue
            tb, yb = tube[has], y[has]
            ylo = np.where(tb, yb, np.inf).min(axis=1).astype(float)
            yhi = np.where(tb, yb, -np.inf).max(axis=1).astype(float)
            w = yhi - ylo
            left = tb & (yb <= (ylo + tol)[:, None])
            right = tb & (yb >= (yhi - tol)[:, None])
            nb, qb = NQ[has], Q[has]
            lf = left.astype(np.float32)[:, None, :]
            rf = right.astype(np.float32)[:, None, :]
            nL = _unit((lf @ nb)[:, 0].astype(float))
            nR = _unit((rf @ nb)[:, 0].astype(float))
            cL = (lf @ qb)[:, 0].astype(float) / left.sum(axis=1)[:, None]
            cR = (rf @ qb)[:, 0].astype(float) / right.sum(axis=1)[:, None]
            line = _unit(cR - cL)
            share_l = (left & (nb[..., 1] <= -cos0)).sum(axis=1) / left.sum(axis=1)
            share_r = (right & (nb[..., 1] >= cos0)).sum(axis=1) / right.sum(axis=1)
            anti = (
                (share_l >= config.antipodal_share)
                & (share_r >= config.antipodal_share)
                & (-nL[:, 1] >= cos0)
                & (nR[:, 1] >= cos0)
                & (-np.sum(nL * line, axis=1) >= cos0)
                & (np.sum(nR * line, axis=1) >= cos0)
            )
            counts["not_antipodal"] += int(np.sum(~anti))
            if np.any(anti):
                min_anti = min(min_anti, float(w[anti].min()))
            opening = w + config.clearance
            narrowest = max(gripper.min_width, config.min_object_width)
            fits = anti & (opening <= gripper.max_width + 1e-9) & (w >= narrowest)
            counts["too_wide"] += int(np.sum(anti & ~fits))
            sel = np.flatnonzero(fits)
            if len(sel) == 0:
                continue
            rows = has[sel]
            opening = opening[sel]
            shift = (ylo[sel] + yhi[sel]) / 2.0
            d = gripper.finger_depth(np.clip(opening, gripper.min_width, gripper.max_width))
            xs = xt[rows]
            yc = np.abs(y[rows] - shift[:, None].astype(np.float32))
            half = (opening / 2.0)[:, None].astype(np.float32)
            d32 = d[:, None].astype(np.float32)
            # boxes grown by the margin: the voxel cloud sits up to ~a voxel off the surface
            finger = (
                zm[rows]
                & (xs >= -d32 - m)
                & (xs <= half_pad + m)
                & (yc >= half - m)
                & (yc <= half + thick + m)
            )
            palm = (
                zpm[rows] & (xs < -d32 + m) & (xs >= -d32 - palm_x - m) & (yc <= palm_y / 2.0 + m)
            )
            # between the fingers, behind the pads, the object must be no wider than at the
            # pads, or the fingers would touch it there first
            inside = (
                zf[rows]
                & (xs >= -d32)
                & (xs < -half_pad)
                & (yc > (w[sel] / 2.0 + tol)[:, None].astype(np.float32))
            )
            free = ~(finger | palm | inside).any(axis=1)
            counts["collision"] += int(np.sum(~free))
            if not np.any(free):
                continue
            ok = sel[free]
            local = has[ok]
            q = _quality(tb[ok], Q[local], NQ[local], float(t), (half_pad, half_h), config, rng)
            gi = start + local  # global candidate indices
            valid[gi, k] = True
            widths[gi, k] = w[ok]
            quality[gi, k] = q
            Rg, Og = R[local], O[local]
            centres[gi, k] = Og + Rg[:, :, 0] * t + Rg[:, :, 1] * shift[free][:, None]
    counts["valid"] = int(valid.sum())
    return HandEvaluation(valid, centres, widths, quality, counts, min_anti)
