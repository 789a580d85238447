"""`vkvol validate [PATH ...]`: every shader file of a tree compiled and validated as
glslangValidator -V plus spirv-val would, in one runner process, in parallel; then every test
case (a folder with a case.toml) rendered under a watchdog, its SPIR-V held to its budget and
its images to their golden references; reports for CI (text or GitHub annotations on stdout,
`--junit FILE`, `--json FILE`, the review page `--out DIR/index.html`). Exit 0 when every
module and case passes (or is skipped: no main()), 1 when any fails, times out or crashes, 2 for
a bad command line or a bad vkvol.toml or case.toml."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..files import atomic_path
from ..paths import default_cache_dir
from ..runner.locate import RunnerNotFoundError
from ..validate import (
    CONFIG_NAME,
    DiscoverError,
    Module,
    ValidateError,
    github_annotations,
    json_report,
    junit_xml,
    modules,
    plain_modules,
    shader_files,
    text_report,
    validate_modules,
)
from ..validate.cases import Case, case_folders, load_case
from ..validate.config import load_config
from ..validate.golden import CaseOptions, CaseResult, load_history, run_case, save_history
from ..validate.results import TARGET_ENVS
from ..validate.review import write_review
from .common import EXIT_ENVIRONMENT, error, timeout_seconds, unwritable_folder

EXIT_FAILED = 1
EXIT_USAGE = 2
DEFAULT_CASE_TIMEOUT_S = 60.0
HISTORY_FILE = Path("validate") / "spirv-sizes.json"


def add_parser(commands: Any) -> None:
    validate = commands.add_parser(
        "validate",
        help="compile and validate every shader file of a tree (CI shader validation)",
        description="Compile every shader file under the PATHs (named for its stage: name.frag "
        "or name.frag.glsl) as glslangValidator -V does, validate each module with SPIRV-Tools, "
        "and report: exit 0 when all pass, 1 when any fails.",
    )
    validate.add_argument("paths", type=Path, nargs="*", default=[Path(".")], metavar="PATH",
                          help="shader files or folders (default: the current folder)")  # fmt: skip
    validate.add_argument("--target-env", choices=TARGET_ENVS,
                          help="default: the tree's vkvol.toml's, else vulkan1.2")  # fmt: skip
    validate.add_argument("-I", dest="includes", type=Path, action="append", default=[],
                          metavar="DIR", help="include folder (repeatable)")  # fmt: skip
    validate.add_argument("-D", dest="defines", action="append", default=[],
                          metavar="NAME[=VALUE]", help="define (repeatable)")  # fmt: skip
    validate.add_argument("--format", choices=("text", "github"), default="text",
                          help="stdout: a text report, or GitHub Actions annotations")  # fmt: skip
    validate.add_argument("--junit", type=Path, metavar="FILE", help="write JUnit XML")
    validate.add_argument("--json", type=Path, metavar="FILE", help="write every verdict as JSON")
    validate.add_argument("--emit-spirv", type=Path, metavar="DIR",
                          help="write each module to DIR/PATH.spv")  # fmt: skip
    validate.add_argument("--jobs", type=_jobs, metavar="N",
                          help="files compiled at once (default: one per core)")  # fmt: skip
    validate.add_argument("--cache-dir", type=Path, metavar="DIR",
                          help="SPIR-V cache, keyed by content (default: render's)")  # fmt: skip
    validate.add_argument("--no-cache", action="store_true", help="compile every file")
    validate.add_argument("--interface", action="store_true",
                          help="hold each module to vkvol_interface.h")  # fmt: skip
    cases = validate.add_argument_group("test cases (folders with a case.toml)")
    cases.add_argument("--out", type=Path, metavar="DIR",
                       help="write failing cases' render, reference and heatmap, and "
                       "DIR/index.html to review them")  # fmt: skip
    cases.add_argument("--update-goldens", action="store_true",
                       help="write every case image as its golden reference (ref/NAME.exr on "
                       "lavapipe, ref/NAME.DRIVER.exr on another driver, or the variant there "
                       "is), instead of comparing")  # fmt: skip
    cases.add_argument("--timeout", type=timeout_seconds, default=DEFAULT_CASE_TIMEOUT_S,
                       metavar="S", help="seconds one render may take before the case is a "
                       f"timeout (default {DEFAULT_CASE_TIMEOUT_S:g}); the runner is killed "
                       "a few seconds after")  # fmt: skip
    cases.add_argument("--repeat-determinism", action="store_true",
                       help="render each case again, and at another lavapipe thread count, "
                       "and fail it on any difference")  # fmt: skip
    cases.add_argument("--device", metavar="SEL", help="which Vulkan device renders the cases")
    cases.add_argument("--no-validation-layers", dest="validation", action="store_false",
                       help="render without the Khronos validation layer (on by default: "
                       "a validation message fails the case)")  # fmt: skip
    cases.add_argument("--history", type=Path, metavar="FILE",
                       help="where each pipeline's SPIR-V size is kept for the next run "
                       "(default: CACHE/validate/spirv-sizes.json)")  # fmt: skip
    validate.set_defaults(run=run)


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--jobs {text}: not a whole number") from None
    if not 1 <= value <= 256:
        raise argparse.ArgumentTypeError(f"--jobs {text}: must be 1 to 256")
    return value


def _write(path: Path, data: bytes) -> None:
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)


def _configs(path: Path) -> list[Path]:
    """The vkvol.toml files at or below a folder (hidden folders left out), outermost first."""
    found = [
        config
        for config in path.glob(f"**/{CONFIG_NAME}")
        if not any(part.startswith(".") for part in config.relative_to(path).parts)
    ]
    return sorted(found, key=lambda config: (len(config.parts), config))


def _modules(args: argparse.Namespace) -> tuple[list[Module], str | None]:
    """The modules of every PATH: a folder with a vkvol.toml by its table (a vkvol.toml below
    it takes its own folder over), any other file by its stage; and the target environment the
    first vkvol.toml names."""
    made: list[Module] = []
    plain: list[Path] = []
    target_env = None
    for path in args.paths:
        configs = _configs(path) if path.is_dir() else []
        if not configs:
            plain.append(path)
            continue
        roots = [config.parent for config in configs]
        for config in configs:
            loaded = load_config(config)
            inner = [r for r in roots if r != config.parent and r.is_relative_to(config.parent)]
            made += [
                m
                for m in modules(config, loaded, args.includes, args.defines, args.interface)
                if not any(m.file.is_relative_to(r) for r in inner)
            ]
            target_env = target_env or loaded.validate_.target_env
        outside = [f for f in shader_files([path]) if not any(f.is_relative_to(r) for r in roots)]
        made += plain_modules(outside, args.includes, args.defines, args.interface)
    if plain:
        made += plain_modules(shader_files(plain), args.includes, args.defines, args.interface)
    return made, target_env


def _history_path(args: argparse.Namespace) -> Path | None:
    if args.history is not None:
        return args.history
    cache = default_cache_dir()
    return cache / HISTORY_FILE if cache is not None else None


def _run_cases(args: argparse.Namespace, cases: list[Case]) -> list[CaseResult]:
    """Each case in turn (a case's runner already uses every core), its verdict on stderr as
    it comes."""
    history_path = _history_path(args)
    options = CaseOptions(
        out=args.out,
        update_goldens=args.update_goldens,
        timeout=args.timeout,
        repeat_determinism=args.repeat_determinism,
        device=args.device,
        validation=args.validation,
        history=load_history(history_path),
    )
    done = []
    for index, case in enumerate(cases):
        result = run_case(case, options)
        print(f"vkvol: case {index + 1}/{len(cases)} {result.label}: {result.status} "
              f"({result.seconds:.1f} s)", file=sys.stderr)  # fmt: skip
        done.append(result)
    if history_path is not None:
        try:
            save_history(history_path, options.history)
        except OSError as problem:
            error(f"cannot record the SPIR-V sizes in {history_path}: {problem}")
    return done


def run(args: argparse.Namespace) -> int:
    if args.out is not None and (problem := unwritable_folder(args.out)):
        error(f"--out: {problem}")
        return EXIT_USAGE
    try:
        found, configured_env = _modules(args)
        cases = [load_case(folder) for folder in case_folders(args.paths)]
    except DiscoverError as problem:
        error(str(problem))
        return EXIT_USAGE
    try:
        results = validate_modules(
            found,
            target_env=args.target_env or configured_env or "vulkan1.2",
            jobs=args.jobs,
            emit_spirv=args.emit_spirv,
            cache_dir=args.cache_dir,
            no_cache=args.no_cache,
        )
        case_results = _run_cases(args, cases)
    except (RunnerNotFoundError, ValidateError) as problem:
        error(str(problem))
        return EXIT_ENVIRONMENT
    try:
        if args.junit is not None:
            _write(args.junit, junit_xml(results, case_results))
        if args.json is not None:
            _write(args.json, json_report(results, case_results).encode("utf-8"))
        if args.out is not None:
            tolerances = {c.case: _tolerance(cases, c) for c in case_results}
            write_review(args.out, results, case_results, tolerances)
    except OSError as problem:
        error(f"cannot write the report: {problem}")
        return EXIT_ENVIRONMENT
    report = (
        github_annotations(results, case_results)
        if args.format == "github"
        else text_report(results, case_results)
    )
    sys.stdout.write(report + "\n")
    failed = any(r.status == "fail" for r in results)
    failed = failed or any(c.status in ("fail", "timeout", "crash") for c in case_results)
    return EXIT_FAILED if failed else 0


def _tolerance(cases: list[Case], result: CaseResult) -> dict[str, float]:
    case = next(c for c in cases if str(c.folder) == result.case)
    return case.config.tolerance.model_dump()
