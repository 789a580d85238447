"""The `vkvol` command line.

vkvol render SCENE.toml --out DIR [--set KEY=VALUE ...] [--validation] [--device SEL]
vkvol preview SCENE.toml [--out DIR] [--set KEY=VALUE ...] [--validation] [--device SEL]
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
import importlib
import sys
from collections.abc import Sequence

from .. import __version__

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

# The module of this package that defines each command, in the order `vkvol --help` lists
# them. A call imports only its command's module (`vkvol render` loads neither the service nor
# the validator nor the plots); --help, --version and a command that is not one import all.
COMMAND_MODULES = {
    "render": "render",
    "preview": "preview",
    "bake": "bake",
    "gallery": "gallery",
    "reference": "reference",
    "sweep": "sweep",
    "stability": "stability",
    "validate": "validate",
    "serve": "serve",
    "worker": "worker",
    "submit": "client",
    "jobs": "client",
    "cancel": "client",
}


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser of the `vkvol` command line `argv`: with its command's subparser alone when
    argv names one, else with every command's."""
    parser = argparse.ArgumentParser(
        prog="vkvol", description="Render and test Vulkan GLSL volume shaders."
    )
    parser.add_argument("--version", action="version", version=f"vkvol {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    if argv and argv[0] in COMMAND_MODULES:
        modules = [COMMAND_MODULES[argv[0]]]
    else:
        modules = list(dict.fromkeys(COMMAND_MODULES.values()))
    for name in modules:
        importlib.import_module(f"{__name__}.{name}").add_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_request:  # --help, --version, usage errors
        code = exit_request.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    from .common import EXIT_ENVIRONMENT, EXIT_INTERRUPTED, error, exit_on_sigterm

    with exit_on_sigterm():
        try:
            return int(args.run(args))
        except KeyboardInterrupt as stop:  # Ctrl-C: one line, not a traceback
            error(f"interrupted: {stop}" if str(stop) else f"interrupted: vkvol {args.command}")
            return EXIT_INTERRUPTED
        except ModuleNotFoundError as absent:
            # An optional package left out (the bundle carries only what rendering needs); a
            # module of vkvol itself missing is a broken install and keeps its traceback.
            if not absent.name or absent.name.split(".", 1)[0] == "vkvol":
                raise
            from ..optional import missing_message

            error(missing_message(absent.name, f"vkvol {args.command}"))
            return EXIT_ENVIRONMENT
