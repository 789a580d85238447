"""Volume files for the tests that OpenVDB's own Python bindings write (tests/tools)."""

from __future__ import annotations

import subprocess
from pathlib import Path

from .paths import SYSTEM_PYTHON, TOOLS


def write_fog_sphere_vdb(path: Path, voxels: int, radius: float) -> Path:
    """An OpenVDB fog volume: a sphere of `radius` on `voxels` voxels across [-1, 1], its
    surface a two-voxel ramp (tests/tools/write_fog_sphere_vdb.py, under Debian's Python)."""
    writer = TOOLS / "write_fog_sphere_vdb.py"
    subprocess.run([SYSTEM_PYTHON, str(writer), str(path), str(voxels), str(radius)], check=True)
    return path
