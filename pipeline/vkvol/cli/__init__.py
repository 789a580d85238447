"""The `vkvol` command line.

vkvol render SCENE.toml --out DIR [--set KEY=VALUE ...] [--validation] [--device SEL]
vkvol bake SCENE.toml --out DIR [--set KEY=VALUE ...] [--noise [--noise-cells N]]
vkvol gallery --out DIR [SCENE.toml ...] [--validation] [--device SEL]
vkvol sweep SCENE.toml --out DIR [--param KEY=V1,V2,... | KEY=START:STOP:COUNT ...] [--zip]
            [--repeat N] [--budget METRIC=VALUE] [--max-points N] [--set KEY=VALUE ...]
vkvol reference SCENE.toml --out DIR
vkvol stability --out DIR [--random-rays N]
vkvol validate [PATH ...] [--junit FILE] [--json FILE] [--format text|github] [--out DIR] ...
vkvol serve [--host H] [--port P] [--data DIR] [--workers N] [--scene-root DIR] [--token-file F]
            [--database URL] [--broker URL]
vkvol submit SCENE.toml --server URL [--param ...] [--set ...] [--wait] [--download DIR]
vkvol jobs --server URL [--state S];  vkvol cancel JOB --server URL
vkvol worker --broker redis://H:P/0 --database URL [--data DIR] [--threads N]

Ctrl-C ends any of them with one line and exit code 130.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from .. import __version__
from . import (
    bake,
    client,
    gallery,
    reference,
    render,
    serve,
    stability,
    sweep,
    validate,
    worker,
)
from .common import EXIT_ENVIRONMENT, EXIT_INTERRUPTED, EXIT_SCENE, error, exit_on_sigterm

__all__ = ["EXIT_ENVIRONMENT", "EXIT_SCENE", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vkvol", description="Render and test Vulkan GLSL volume shaders."
    )
    parser.add_argument("--version", action="version", version=f"vkvol {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in (
        render,
        bake,
        gallery,
        reference,
        sweep,
        stability,
        validate,
        serve,
        worker,
        client,
    ):
        command.add_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_request:  # --help, --version, usage errors
        code = exit_request.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    with exit_on_sigterm():
        try:
            return int(args.run(args))
        except KeyboardInterrupt as stop:  # Ctrl-C: one line, not a traceback
            error(f"interrupted: {stop}" if str(stop) else f"interrupted: vkvol {args.command}")
            return EXIT_INTERRUPTED
