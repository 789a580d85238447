"""`vkvol sweep SCENE.toml --out DIR [--param ...]`: a parameter sweep and its report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..cpu.converge import WorkerDied
from ..runner.process import EXIT_IMAGES_FAILED
from ..sweep import MAX_SWEEP_POINTS, SweepFailed, SweepInterrupted, config_from, run_sweep
from .common import (
    EXIT_ENVIRONMENT,
    PIPELINE_ERRORS,
    add_device_options,
    add_out,
    add_overrides,
    bounded_int,
    error,
    failure,
    report_problems,
)


def add_parser(commands: Any) -> None:
    sweep = commands.add_parser(
        "sweep",
        help="render a parameter sweep and report its speed against its error",
        description="Render every point of a sweep of SCENE.toml's keys in one runner process, "
        "time each (a warm-up, then the median of the repeats), score it against the scene's "
        "reference, and write DIR/manifest.json, results.csv, report.md, report.html, "
        "pareto.png, contact.png (and a flipbook atlas for sweeps over volume.time). The "
        "parameters come from --param, else the scene's [sweep] table. A rerun reuses the "
        "points already rendered.",
    )
    sweep.add_argument("scene", type=Path, metavar="SCENE.toml")
    add_out(sweep)
    sweep.add_argument(
        "--param",
        dest="params",
        action="append",
        default=[],
        metavar="KEY=VALUES",
        help="a swept key: KEY=V1,V2,... (TOML values) or KEY=START:STOP:COUNT (repeatable; "
        "replaces the scene's [sweep] params)",
    )
    sweep.add_argument(
        "--zip", action="store_true", help="pair the parameters' values instead of the grid"
    )
    sweep.add_argument(
        "--repeat", type=int, metavar="N", help="timed renders per point (default: [sweep], 3)"
    )
    sweep.add_argument(
        "--budget",
        metavar="METRIC=VALUE",
        help="the error budget of the recommendation: flip=V, rmse=V or max_abs=V "
        "(default: [sweep], flip=0.01)",
    )
    sweep.add_argument(
        "--max-points",
        type=bounded_int(1),
        metavar="N",
        help=f"refuse a sweep of more than N points, counted before any is made (default "
        f"{MAX_SWEEP_POINTS}, MAX_SWEEP_POINTS)",
    )
    add_overrides(sweep, " of every point")
    add_device_options(sweep)
    sweep.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    try:
        config = config_from(
            args.scene,
            args.out,
            params=args.params,
            zip_values=args.zip,
            repeat=args.repeat,
            budget=args.budget,
            overrides=args.overrides,
            validation=args.validation,
            device=args.device,
            timeout=args.timeout,
            strict=args.strict,
            max_points=args.max_points,
        )
        outcome = run_sweep(config)
    except PIPELINE_ERRORS as problem:
        kept = Path(args.out) / "points"
        after = f"; the points rendered before it are kept in {args.out}"
        return failure(problem, args.scene, after if any(kept.glob("p*.json")) else "")
    except (SweepInterrupted, SweepFailed) as problem:
        error(str(problem))
        return problem.exit_code
    except WorkerDied as problem:
        error(str(problem))
        return EXIT_ENVIRONMENT
    except OSError as problem:
        error(f"cannot write the sweep into {args.out}: {problem}")
        return EXIT_ENVIRONMENT
    print(
        f"vkvol: {outcome.rendered} point(s) rendered, {outcome.reused} reused from an earlier run"
    )
    print(f"vkvol: {outcome.recommendation}")
    print(f"  report:   {outcome.files['report_html']}")
    print(f"            {outcome.files['report_md']}")
    plot = outcome.files["pareto_png"]
    print(f"  plot:     {plot if plot is not None else outcome.files['left_out']['pareto_png']}")
    print(f"  manifest: {outcome.manifest_path}")
    if outcome.failed:
        error(
            f"{len(outcome.failed)} point(s) failed alone and are listed in the report; the "
            "others are scored"
        )
        report_problems(outcome.not_finite, args.strict)
        return EXIT_IMAGES_FAILED
    return report_problems(outcome.not_finite, args.strict)
