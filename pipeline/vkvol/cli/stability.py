"""`vkvol stability --out DIR`: the shaders' hard-case suites on the device, as markdown."""

from __future__ import annotations

import argparse
from typing import Any

from ..files import write_text
from ..runner import RunnerError, RunnerNotFoundError, chosen_device, find_runner
from ..stability import MAX_RANDOM_RAYS, ProbeError, report_markdown, run_suites
from .common import EXIT_ENVIRONMENT, add_out, bounded_int, error, unwritable_folder


def add_parser(commands: Any) -> None:
    stability = commands.add_parser(
        "stability",
        help="run the hard-case suites of the shaders on the device and report them",
        description="Run the slab-test, integrator and noise suites on the Vulkan device through "
        "the runner's probe mode, each case against an fp64 reference and its bound, and write "
        "DIR/stability.md. Exits 1 when a case fails.",
    )
    add_out(stability)
    stability.add_argument(
        "--random-rays",
        type=bounded_int(0, MAX_RANDOM_RAYS, "MAX_RANDOM_RAYS", "a whole number of rays"),
        default=MAX_RANDOM_RAYS,
        metavar="N",
        help=f"random rays aimed at box edges and corners, 0 to {MAX_RANDOM_RAYS} "
        f"(MAX_RANDOM_RAYS, the default)",
    )
    stability.add_argument("--no-validation", action="store_true", help="skip validation layers")
    stability.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    try:
        runner = find_runner()
        if (why := unwritable_folder(args.out)) is not None:
            error(why)
            return EXIT_ENVIRONMENT
        # The probes run on the runner's default device.
        device = str(chosen_device(None, runner).get("name", "unknown device"))
        rows = run_suites(runner, args.random_rays, validation=not args.no_validation)
    except (RunnerNotFoundError, RunnerError, ProbeError) as problem:
        error(str(problem))
        return EXIT_ENVIRONMENT
    report = args.out / "stability.md"
    try:
        write_text(report, report_markdown(rows, device))
    except OSError as problem:
        error(f"cannot write {report}: {problem.strerror or problem}")
        return EXIT_ENVIRONMENT
    failed = [r for r in rows if not r.passed]
    for r in failed:
        error(f"{r.suite}: {r.case}: {r.measured} (bound {r.bound})")
    print(f"vkvol: {len(rows) - len(failed)} of {len(rows)} stability cases pass; {report}")
    return 1 if failed else 0
