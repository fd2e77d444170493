"""The thesis' grasp protocol on any library objects (``mobigrasp experiment objects``).

The thesis-table protocol (:mod:`mobigrasp.experiments.thesis_table`) with three changes that
make it a user's measurement of their own objects:

- the rows are library objects by name, each the simulated object and the one asked for;
- each trial's object rests in one of its stable resting poses, drawn with their probabilities
  (:meth:`~mobigrasp.objects.ObjectModel.rest_poses`), not upright as modelled: a flat box lies
  flat, a can may stand or lie;
- a row's seeds come from its name, not its place in the list, so the trials of an object are
  the same whichever objects run beside it.

The summary adds the planning time per trial (the stage "grasp choice + base placement").
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from mobigrasp.errors import ConfigError
from mobigrasp.experiments.thesis_table import TrialSpec, summarise

__all__ = ["PLANNING_STAGE", "object_rows", "object_trial_specs", "summarise_objects"]

#: The stage whose time is the planning time of a trial.
PLANNING_STAGE = "grasp choice + base placement"


def object_rows(names: Sequence[str]) -> tuple[tuple[str, str, str, None], ...]:
    """The protocol's rows of library objects ``names``: (row, simulated, asked for, mass)."""
    if not names:
        raise ConfigError("give at least one object (--objects NAME[,NAME...])")
    dup = sorted({n for n in names if list(names).count(n) > 1})
    if dup:
        raise ConfigError(f"object(s) {', '.join(dup)} given more than once")
    return tuple((n, n, n, None) for n in names)


def _row_seed(name: str) -> int:
    """0..99 from the object's name (CRC-32), the row's part of its trials' seeds."""
    return zlib.crc32(name.encode()) % 100


def object_trial_specs(
    names: Sequence[str],
    trials: int,
    seed: int,
    presets: Sequence[str] = ("default",),
    *,
    resting: str = "stable",
) -> list[TrialSpec]:
    """Every (object, trial, preset); trial k of object ``name`` has seed
    ``seed * 100000 + 1000 * (crc32(name) % 100) + k``, shared by the presets."""
    if trials < 1 or trials > 999:
        raise ConfigError(f"trials must be in [1, 999], got {trials}")
    if resting not in ("stable", "upright"):
        raise ConfigError(f"unknown resting mode {resting!r}; use stable or upright")
    return [
        TrialSpec(
            row,
            sim,
            target,
            mass,
            k,
            int(seed) * 100_000 + 1000 * _row_seed(row) + k,
            p,
            resting=resting,  # type: ignore[arg-type]
        )
        for row, sim, target, mass in object_rows(names)
        for k in range(trials)
        for p in presets
    ]


def _planning_seconds(record: dict[str, Any]) -> float | None:
    times = [s["seconds"] for s in record.get("stages", []) if s["stage"] == PLANNING_STAGE]
    return float(sum(times)) if times else None


def summarise_objects(records: Sequence[dict[str, Any]], rows: Sequence[str]) -> dict[str, Any]:
    """:func:`~mobigrasp.experiments.thesis_table.summarise` plus, per variant and row, the
    planning time's median and max [s] (over the trials that planned) and why trials stopped."""
    out = summarise(records, rows)
    for key, s in out.items():
        recs = [r for r in records if r.get("variant") == key]
        for row in [None, *rows]:
            rr = [r for r in recs if row is None or r["row"] == row]
            t = [x for x in map(_planning_seconds, rr) if x is not None]
            stats = {
                "planning_s_median": float(np.median(t)) if t else None,
                "planning_s_max": float(np.max(t)) if t else None,
            }
            reasons: dict[str, int] = {}
            for r in rr:
                if r["label"] == "failure":
                    why = str(r.get("reason", "")).split(":")[0][:80]
                    reasons[why] = reasons.get(why, 0) + 1
            target = s if row is None else s["rows"][row]
            target.update(stats)
            target["failure_reasons"] = dict(sorted(reasons.items(), key=lambda kv: -kv[1]))
    return out
