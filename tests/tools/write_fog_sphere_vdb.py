"""Writes a fog-volume sphere as an OpenVDB file with OpenVDB's own Python bindings.

Runs under Debian's system Python (python3-openvdb), not the project virtualenv:
    /usr/bin/python3 tests/tools/write_fog_sphere_vdb.py OUT.vdb N RADIUS [RAMP_VOXELS]

The grid covers the box [-1, 1]^3 with N^3 voxels whose centres sit at
-1 + (i + 0.5) * 2 / N. The density falls from 1 to 0 across RAMP_VOXELS voxels (default 2)
centred on the sphere's surface, as smoothstep(x) of x = clamp(0.5 - (r - RADIUS) / width, 0, 1):
a ramp point-symmetric about the surface keeps every chord's optical depth that of the sharp
sphere to second order in the width, and a smooth one lets trilinear filtering follow it.
"""

import sys

import numpy as np
import pyopenvdb as vdb


def main() -> None:
    path, n, radius = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    ramp_voxels = float(sys.argv[4]) if len(sys.argv) > 4 else 2.0
    voxel = 2.0 / n
    centres = -1.0 + (np.arange(n) + 0.5) * voxel
    x, y, z = np.meshgrid(centres, centres, centres, indexing="ij")
    r = np.sqrt(x * x + y * y + z * z)
    x = np.clip(0.5 - (r - radius) / (ramp_voxels * voxel), 0.0, 1.0)
    density = (x * x * (3.0 - 2.0 * x)).astype(np.float32)
    grid = vdb.FloatGrid()
    grid.copyFromArray(density)  # array index [i, j, k] is voxel (i, j, k)
    grid.gridClass = vdb.GridClass.FOG_VOLUME
    grid.name = "density"
    # Index space to world: world = index * voxel + (-1 + voxel / 2), so index i's centre is at
    # -1 + (i + 0.5) * voxel. OpenVDB matrices act on row vectors.
    offset = -1.0 + 0.5 * voxel
    grid.transform = vdb.createLinearTransform(
        [[voxel, 0, 0, 0], [0, voxel, 0, 0], [0, 0, voxel, 0], [offset, offset, offset, 1]]
    )
    vdb.write(path, grids=[grid])


if __name__ == "__main__":
    main()
