"""`vkvol validate [PATH ...]`: every shader file of a tree compiled and validated as
glslangValidator -V plus spirv-val would, in one runner process, in parallel; reports for CI
(text or GitHub annotations on stdout, `--junit FILE`, `--json FILE`). Exit 0 when every file
passes (or is skipped: no main()), 1 when any fails, 2 for a bad command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..files import atomic_path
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
from ..validate.config import load_config
from ..validate.results import TARGET_ENVS
from .common import EXIT_ENVIRONMENT, error

EXIT_FAILED = 1
EXIT_USAGE = 2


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


def _modules(args: argparse.Namespace) -> tuple[list[Module], str | None]:
    """The modules of every PATH (a folder with a vkvol.toml by its table, any other by its
    stage files), and the target environment a vkvol.toml names."""
    made: list[Module] = []
    plain: list[Path] = []
    target_env = None
    for path in args.paths:
        config = path / CONFIG_NAME
        if path.is_dir() and config.is_file():
            loaded = load_config(config)
            made += modules(config, loaded, args.includes, args.defines, args.interface)
            target_env = target_env or loaded.validate_.target_env
        else:
            plain.append(path)
    if plain:
        made += plain_modules(shader_files(plain), args.includes, args.defines, args.interface)
    return made, target_env


def run(args: argparse.Namespace) -> int:
    try:
        found, configured_env = _modules(args)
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
    except (RunnerNotFoundError, ValidateError) as problem:
        error(str(problem))
        return EXIT_ENVIRONMENT
    try:
        if args.junit is not None:
            _write(args.junit, junit_xml(results))
        if args.json is not None:
            _write(args.json, json_report(results).encode("utf-8"))
    except OSError as problem:
        error(f"cannot write the report: {problem}")
        return EXIT_ENVIRONMENT
    report = github_annotations(results) if args.format == "github" else text_report(results)
    sys.stdout.write(report + "\n")
    return EXIT_FAILED if any(r.status == "fail" for r in results) else 0
