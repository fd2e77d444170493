"""``mobigrasp experiment``: the thesis' grasp experiment (Table 7.1) in simulation.

``thesis-table``: the bottle, the medicine box and two milk cartons (the second one half full),
``--trials`` placements each, our pipeline and the thesis' recipe on the same seeds. ``ycb``:
the same protocol with the four YCB objects of the default library; ``objects``: on any
library objects, each in its stable resting poses (:mod:`.experiment_objects`). They write
``<name>.md`` (the table), ``<name>.json`` (summary and every trial) and ``<name>.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from mobigrasp.cli.args import positive_int, seed

__all__ = ["register"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "experiment",
        help="the thesis' grasp experiments in simulation",
        description=__doc__.splitlines()[0],
    )
    sub = p.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)
    for name, help_text in (
        ("thesis-table", "bottle, medicine box, two cartons (Table 7.1)"),
        ("ycb", "the same protocol with the YCB objects"),
        (
            "localization-stress",
            "thesis-table with errors injected into the robot's pose, with and without the "
            "wrist step",
        ),
    ):
        q = sub.add_parser(name, help=help_text)
        q.add_argument(
            "--trials", type=positive_int, default=20, help="trials per object (default 20)"
        )
        q.add_argument("--seed", type=seed, default=0, help="base seed of the placements")
        q.add_argument(
            "--backend",
            choices=("local", "ray", "serial"),
            default="local",
            help="run trials in a local process pool (default), on Ray, or serially",
        )
        q.add_argument(
            "--workers", type=positive_int, default=None, help="local processes (default: CPUs)"
        )
        q.add_argument("--out", default="experiment_out", help="output folder")
        q.add_argument(
            "--library",
            default=None,
            help="object library folder (default ./objects or $MOBIGRASP_LIBRARY)",
        )
        q.add_argument("--mode", default="1280x720", help="ZED2 camera mode of the frames")
        q.add_argument(
            "--conditions",
            default="default",
            help="the simulated conditions: default, or thesis (calibrated against the thesis' "
            "real result; docs/results/calibration.md)",
        )
        stress = name == "localization-stress"
        q.add_argument(
            "--presets",
            default="default" if stress else "default,thesis",
            help="comma-separated pipeline presets to run (default: "
            + ("default)" if stress else "default,thesis)"),
        )
        if stress:
            q.add_argument(
                "--levels",
                type=_levels,
                default=(1.0, 2.0, 4.0),
                help="comma-separated error levels L: L cm and L deg each (default 1,2,4), "
                "beside no error",
            )
        else:
            q.add_argument(
                "--wrist",
                action="store_true",
                help="our pipeline with its wrist step (look from the pre-grasp, then grasp), "
                "beside the same without it",
            )
            q.add_argument(
                "--loc-error",
                type=float,
                nargs=2,
                default=None,
                metavar=("CM", "DEG"),
                help="inject this error into every base pose from the tags",
            )
        q.add_argument(
            "--objects",
            default=None,
            help="comma-separated subset of the table's rows (default: all)",
        )
        q.add_argument("--json", action="store_true", help="print the summary as JSON")
        q.set_defaults(func=run, experiment_name=name)
    from mobigrasp.cli import experiment_objects

    experiment_objects.add_parser(sub)
    from mobigrasp.cli import experiment_unknown

    experiment_unknown.add_parser(sub)
    from mobigrasp.cli import experiment_fetch

    experiment_fetch.add_parser(sub)
    q = sub.add_parser(
        "sensitivity",
        help="success of ours and the thesis' recipe as the depth noise, the camera's "
        "distance and the robot-pose error grow",
    )
    q.add_argument("--trials", type=positive_int, default=5, help="trials per object and point")
    q.add_argument("--seed", type=seed, default=0, help="base seed of the placements")
    q.add_argument("--backend", choices=("local", "ray", "serial"), default="local")
    q.add_argument("--workers", type=positive_int, default=None, help="local processes")
    q.add_argument("--out", default="experiment_out", help="output folder")
    q.add_argument("--library", default=None, help="object library folder")
    q.add_argument(
        "--parameters",
        default="depth_sigma_px,camera_distance_m,loc_error",
        help="comma-separated parameters to sweep (default: all three)",
    )
    q.add_argument("--json", action="store_true", help="print the points as JSON")
    q.set_defaults(func=run_sensitivity, experiment_name="sensitivity")


def _levels(text: str) -> tuple[float, ...]:
    """``1,2,4``: error levels, each in [0, 20] (cm and deg)."""
    try:
        out = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of numbers"
        ) from None
    if not out or any(not 0.0 <= v <= 20.0 for v in out):
        raise argparse.ArgumentTypeError(f"levels {text!r}: give one or more numbers in [0, 20]")
    return out


def _say(args: argparse.Namespace, text: str) -> None:
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def run(args: argparse.Namespace) -> int:
    from mobigrasp.errors import ConfigError, LibraryError
    from mobigrasp.experiments import (
        THESIS_REAL_ROBOT,
        THESIS_ROWS,
        YCB_ROWS,
        experiment_conditions,
        run_trial,
        summarise,
        trial_specs,
        write_report,
    )
    from mobigrasp.io import prepare_out_dir
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.parallel import run_jobs
    from mobigrasp.pipeline.library import ensure_objects, ensure_ycb
    from mobigrasp.sim.camera import CameraConfig

    stress = args.experiment_name == "localization-stress"
    loc_errors: list[tuple[float, float]] = [(0.0, 0.0)]
    if stress:
        loc_errors += [(level / 100.0, level) for level in args.levels if level > 0]
    elif args.loc_error is not None:
        cm, deg = args.loc_error
        if not (0.0 <= cm <= 50.0 and 0.0 <= deg <= 45.0):
            raise ConfigError(f"--loc-error {cm:g} {deg:g}: give CM in [0, 50] and DEG in [0, 45]")
        loc_errors = [(cm / 100.0, deg)]
    wrist = stress or args.wrist
    exp = experiment_conditions(args.conditions, camera_mode=args.mode)
    out = prepare_out_dir(args.out)
    presets = [p.strip() for p in args.presets.split(",") if p.strip()]
    bad = [p for p in presets if p not in ("default", "thesis")]
    if bad or not presets:
        raise ConfigError(f"unknown preset(s) {bad}; choose from default, thesis")
    lib = ObjectLibrary(args.library)
    ycb = args.experiment_name == "ycb"
    table_rows = YCB_ROWS if ycb else THESIS_ROWS
    rows = table_rows
    wanted = None
    if args.objects:
        wanted = [o.strip() for o in args.objects.split(",") if o.strip()]
        unknown = [o for o in wanted if o not in [r[0] for r in rows]]
        if unknown:
            raise ConfigError(
                f"unknown row(s) {', '.join(unknown)}; the "
                f"{args.experiment_name} rows are {', '.join(r[0] for r in rows)}"
            )
        rows = tuple(r for r in rows if r[0] in wanted)
    CameraConfig(mode=exp.camera_mode)  # refuses an unknown mode before any trial
    needed = sorted({r[2] for r in rows})
    if ycb:
        ensure_ycb(lib, needed, progress=lambda m: _say(args, m))
    else:
        ensure_objects(lib, needed, progress=lambda m: _say(args, m))
    broken = {n: why for n, why in lib.scan().items() if why}
    if broken:  # every trial reads the whole library: refuse before the first one
        raise LibraryError(
            f"{len(broken)} object(s) of the library {lib.root} are broken, so no trial can "
            "run: " + "; ".join(broken.values())
        )
    # a subset of the rows keeps the seeds of the whole table (its trials are the same)
    specs = trial_specs(
        table_rows, args.trials, args.seed, presets, only=wanted, wrist=wrist, loc_errors=loc_errors
    )
    _say(
        args,
        f"{args.experiment_name}: {len(rows)} objects x {args.trials} trials x "
        f"{len(specs) // max(1, len(rows) * args.trials)} variants = {len(specs)} trials on "
        f"backend {args.backend}",
    )
    t0 = time.perf_counter()
    jobs = [(s, str(lib.root), exp) for s in specs]
    records = run_jobs(
        run_trial, jobs, backend=args.backend, workers=args.workers, desc="trials", progress=True
    )
    wall = time.perf_counter() - t0
    row_names = [r[0] for r in rows]
    summary = summarise(records, row_names)
    notes = [
        "Protocol: one object upright on the table per trial, position uniform in "
        f"x {exp.region[:2]} m, y {exp.region[2:]} m of the table frame, heading uniform; the "
        f"folded gripper starts {exp.gripper_standoff:.2f} m in front of the table edge; "
        "lift 10 cm, hold 2 s; classes as in the thesis' Table 7.1 (docs/pipeline.md).",
        f"Conditions {exp.conditions}; seeds {args.seed} (base), {args.trials} trials per "
        f"object, camera {args.mode}; "
        f"{len(specs)} trials in {wall:.0f} s wall time on backend {args.backend}.",
    ]
    if not ycb:
        notes.append(
            "The thesis used two milk cartons; the library has one carton model, so "
            "the second (carton_half) is the same carton half full (0.75 kg instead "
            "of 1.5 kg), recognised as 'carton'."
        )
    configs: dict[str, Any] = {}
    for r in records:  # each preset's full configuration once, trials name their preset
        configs.setdefault(r["preset"], r.pop("config", None))
    meta = {
        "pipeline_configs": configs,
        "experiment": args.experiment_name,
        "trials_per_object": args.trials,
        "seed": args.seed,
        "backend": args.backend,
        "camera_mode": args.mode,
        "presets": presets,
        "wrist_step": wrist,
        "loc_errors_m_deg": loc_errors,
        "wall_s": wall,
        "conditions": exp.conditions,
        "experiment_config": exp.__dict__,
        "rows": [list(r) for r in rows],
    }
    name = "ycb" if ycb else ("localization_stress" if stress else "thesis_table")
    files = write_report(
        out,
        name,
        summary,
        records,
        row_names,
        meta,
        title=f"Grasp experiment in simulation: {args.experiment_name}",
        reference=None if ycb else THESIS_REAL_ROBOT,
        notes=notes,
    )
    if args.json:
        print(
            json.dumps(
                {
                    "summary": summary,
                    "files": {k: str(v) for k, v in files.items()},
                    "wall_s": wall,
                },
                default=float,
            )
        )
    else:
        for key, s in summary.items():
            _say(
                args,
                f"{key:7s}: success {100 * s['success_rate']:.1f} %, smooth "
                f"{100 * s['smooth_rate']:.1f} %, stopped {s['stopped']}, safety violations "
                f"{s['joint_limit_violations']}/{s['speed_limit_violations']}/"
                f"{s['robot_table_collisions']}",
            )
            a = s["sensor_agreement"]
            if a["compared"]:
                _say(
                    args,
                    f"         sensors agree with the ground truth in {a['agree']} of "
                    f"{a['compared']} executed grasps",
                )
        if not ycb:
            _say(
                args,
                f"thesis, real robot: success {100 * THESIS_REAL_ROBOT['success_rate']:.2f}"
                f" %, smooth {100 * THESIS_REAL_ROBOT['smooth_rate']:.2f} %",
            )
        _say(args, "wrote " + ", ".join(str(v) for v in files.values()))
        _say(args, f"{len(specs)} trials in {wall:.1f} s")
    return 0


def run_sensitivity(args: argparse.Namespace) -> int:
    from mobigrasp.errors import LibraryError
    from mobigrasp.experiments import THESIS_ROWS, run_trial
    from mobigrasp.experiments.sensitivity import (
        ENVELOPE,
        SWEEPS,
        sensitivity_jobs,
        sensitivity_points,
        write_sensitivity_chart,
    )
    from mobigrasp.io import prepare_out_dir, write_json
    from mobigrasp.objects import ObjectLibrary
    from mobigrasp.parallel import run_jobs
    from mobigrasp.pipeline.library import ensure_objects

    parameters = [p.strip() for p in args.parameters.split(",") if p.strip()]
    jobs = sensitivity_jobs(args.trials, args.seed, parameters)
    out = prepare_out_dir(args.out)
    lib = ObjectLibrary(args.library)
    ensure_objects(lib, sorted({r[2] for r in THESIS_ROWS}), progress=lambda m: _say(args, m))
    broken = {n: why for n, why in lib.scan().items() if why}
    if broken:
        raise LibraryError(
            f"{len(broken)} object(s) of the library {lib.root} are broken: "
            + "; ".join(broken.values())
        )
    n_points = sum(len(SWEEPS[p]) for p in parameters)
    _say(args, f"sensitivity: {n_points} points, {len(jobs)} trials on backend {args.backend}")
    t0 = time.perf_counter()
    records = run_jobs(
        run_trial,
        [(spec, str(lib.root), exp) for _, spec, exp in jobs],
        backend=args.backend,
        workers=args.workers,
        desc="trials",
        progress=True,
    )
    wall = time.perf_counter() - t0
    points = sensitivity_points(jobs, records)
    for r in records:
        r.pop("config", None)
    chart = write_sensitivity_chart(points, out / "sensitivity.png")
    doc = {
        "points": points,
        "envelope_success": ENVELOPE,
        "meta": {
            "experiment": "sensitivity",
            "trials_per_object": args.trials,
            "seed": args.seed,
            "backend": args.backend,
            "parameters": parameters,
            "sweeps": {p: list(SWEEPS[p]) for p in parameters},
            "wall_s": wall,
        },
        "trials": [{**r, "point": dict(j[0])} for j, r in zip(jobs, records, strict=True)],
    }
    path = out / "sensitivity.json"
    write_json(path, doc)
    if args.json:
        slim = [
            {
                "parameter": p["parameter"],
                "value": p["value"],
                "in_envelope": p["in_envelope"],
                **{
                    k: {m: p[k][m] for m in ("success_rate", "smooth_rate", "trials")}
                    for k in ("ours", "thesis")
                    if k in p
                },
            }
            for p in points
        ]
        print(json.dumps({"points": slim, "files": [str(path), str(chart)], "wall_s": wall}))
    else:
        for p in points:
            line = f"{p['parameter']:18s} {p['value']:5g}:"
            for k in ("ours", "thesis"):
                if k in p:
                    succ, smooth = 100 * p[k]["success_rate"], 100 * p[k]["smooth_rate"]
                    line += f"  {k} {succ:5.1f} % ({smooth:5.1f} % smooth)"
            if p["in_envelope"] is False:
                line += f"  <- ours below {100 * ENVELOPE:.0f} %"
            _say(args, line)
        _say(args, f"wrote {path}, {chart}; {len(jobs)} trials in {wall:.1f} s")
    return 0
