"""Outcome classes (thesis Table 7.1) from synthetic pose traces."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mobigrasp.config import from_mapping
from mobigrasp.errors import ConfigError
from mobigrasp.geometry import RigidTransform
from mobigrasp.pipeline import OutcomeConfig, PoseTrace, classify_outcome

RNG = np.random.default_rng(7)


def _pose(t, rotvec=(0.0, 0.0, 0.0), child="flange") -> RigidTransform:
    return RigidTransform.from_axis_angle(rotvec, t, "world", child)


def _trace(
    *,
    slip=(0.0, 0.0, 0.0),
    slip_rot=(0.0, 0.0, 0.0),
    lift=0.10,
    drift=0.0,
    contact=True,
    hand_rot=(0.3, -0.2, 1.0),
) -> PoseTrace:
    """The hand closes at p0, lifts by ``lift``; the object sits ``T_ho`` in the hand, moves by
    ``slip`` / ``slip_rot`` (hand frame) while closing and by ``drift`` (down) while held."""
    p0 = np.array([0.3, -0.1, 0.9])
    T_ho = RigidTransform.from_axis_angle((0.0, 0.2, 0.0), (0.0, 0.0, 0.2), "flange", "object")
    slipped = T_ho.renamed("flange", "x") @ RigidTransform.from_axis_angle(
        slip_rot, slip, "x", "object"
    )
    slipped = slipped.renamed("flange", "object")
    up = np.array([0.0, 0.0, lift])
    hand = {
        "open": _pose(p0, hand_rot),
        "closed": _pose(p0, hand_rot),
        "lifted": _pose(p0 + up, hand_rot),
        "held": _pose(p0 + up, hand_rot),
    }
    rel = {"open": T_ho, "closed": slipped, "lifted": slipped}
    obj = {k: (hand[k] @ v).renamed("world", "object") for k, v in rel.items()}
    # while held the object sinks by ``drift`` in the world (slides down through the fingers)
    sunk = obj["lifted"].matrix.copy()
    sunk[2, 3] -= drift
    obj["held"] = RigidTransform(sunk, "world", "object")
    return PoseTrace(hand, obj, contact)


def test_smooth_when_nothing_moves():
    out = classify_outcome(_trace())
    assert out.label == "smooth" and out.success
    assert out.slip_translation < 1e-9 and out.slip_rotation < 1e-9
    assert out.lift == pytest.approx(0.10)


def test_non_smooth_by_translation_and_by_rotation():
    assert classify_outcome(_trace(slip=(0.0, 0.011, 0.0))).label == "non-smooth"
    assert classify_outcome(_trace(slip=(0.0, 0.009, 0.0))).label == "smooth"
    out = classify_outcome(_trace(slip_rot=(0.0, 0.0, np.radians(6.0))))
    assert out.label == "non-smooth" and out.slip_rotation == pytest.approx(np.radians(6.0))
    assert classify_outcome(_trace(slip_rot=(np.radians(4.0), 0.0, 0.0))).label == "smooth"


def test_slip_is_measured_relative_to_the_hand_not_the_world():
    # the hand turns and moves with the object: nothing moves relative to it
    for _ in range(5):
        out = classify_outcome(_trace(hand_rot=RNG.normal(size=3)))
        assert out.label == "smooth"


def test_failure_not_lifted_and_dropped():
    out = classify_outcome(_trace(lift=0.02))
    assert out.label == "failure" and "not lifted" in out.reason and not out.success
    dropped = classify_outcome(_trace(drift=0.04))
    assert dropped.label == "failure" and "dropped" in dropped.reason
    assert dropped.hold_drift == pytest.approx(0.04)
    lost = classify_outcome(_trace(contact=False))
    assert lost.label == "failure" and "lost" in lost.reason


def test_thresholds_are_configurable():
    tr = _trace(slip=(0.015, 0.0, 0.0))
    assert classify_outcome(tr).label == "non-smooth"
    loose = dataclasses.replace(OutcomeConfig(), slip_translation=0.02)
    assert classify_outcome(tr, loose).label == "smooth"
    strict = from_mapping(OutcomeConfig, {"min_lift_fraction": 1.0})
    assert classify_outcome(_trace(lift=0.095), strict).label == "failure"
    with pytest.raises(ConfigError, match="slip_rotation"):
        from_mapping(OutcomeConfig, {"slip_rotation": 4.0})


def test_trace_needs_every_instant():
    tr = _trace()
    with pytest.raises(ConfigError, match="held"):
        PoseTrace({k: v for k, v in tr.hand.items() if k != "held"}, tr.object)
