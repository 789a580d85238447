"""`vkvol.bake` loads its submodules on first use (the command line names BakeError without
loading numpy): every exported name resolves to its submodule's object, and the package's
`__all__` is its table of exports."""

from __future__ import annotations

import importlib
import subprocess
import sys

import vkvol.bake as bake
from support.paths import REPO_ROOT


def test_every_export_resolves_to_its_submodule() -> None:
    assert sorted(bake.__all__) == sorted(bake._EXPORTS)  # noqa: SLF001
    for name, module in bake._EXPORTS.items():  # noqa: SLF001
        submodule = importlib.import_module(f"vkvol.bake.{module}")
        assert getattr(bake, name) is getattr(submodule, name), name


def test_naming_bake_error_loads_no_baker() -> None:
    probe = "import sys\nfrom vkvol.bake import BakeError\nprint('numpy' in sys.modules)\n"
    done = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(REPO_ROOT / "pipeline"), "PATH": "/usr/bin:/bin"},
    )
    assert done.stdout.strip() == "False"
