"""The `vkvol` command line imports only the module of the command it runs: the table of
commands is the full parser's, and `vkvol render` loads neither the other commands nor the
service, the validator, the reports, the fp64 ports, the bakers or numpy."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from support.paths import REPO_ROOT
from vkvol.cli import COMMAND_MODULES, build_parser


def commands_of(parser: argparse.ArgumentParser) -> set[str]:
    (subparsers,) = [a for a in parser._actions if a.dest == "command"]  # noqa: SLF001
    return set(subparsers.choices)


def test_the_table_names_every_command_of_the_full_parser() -> None:
    assert commands_of(build_parser([])) == set(COMMAND_MODULES)
    assert commands_of(build_parser(["--help"])) == set(COMMAND_MODULES)
    for command in COMMAND_MODULES:
        assert command in commands_of(build_parser([command]))


def test_a_command_imports_its_module_alone() -> None:
    probe = (
        "import json, sys\n"
        "from vkvol.cli import build_parser\n"
        "build_parser(['render', 'scene.toml', '--out', 'x'])\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO_ROOT,
        env={"PYTHONPATH": str(REPO_ROOT / "pipeline"), "PATH": "/usr/bin:/bin"},
    )
    loaded = set(json.loads(done.stdout))
    commands = {name for name in loaded if name.startswith("vkvol.cli.")}
    assert commands == {"vkvol.cli.render", "vkvol.cli.common"}, commands
    # numpy and the bakers load with a scene that needs them (a ramp, baked assets), not here.
    for heavy in ("vkvol.validate", "vkvol.report", "vkvol.cpu", "vkvol.sweep", "service",
                  "fastapi", "matplotlib", "dramatiq", "numpy", "vkvol.bake.grids"):  # fmt: skip
        assert heavy not in loaded, f"vkvol render imported {heavy}"
