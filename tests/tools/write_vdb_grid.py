"""Writes a float fog-volume grid as an OpenVDB file with OpenVDB's own Python bindings.

Runs under Debian's system Python (python3-openvdb), not the project virtualenv:
    /usr/bin/python3 tests/tools/write_vdb_grid.py OUT.vdb VALUES.npy SPEC.json

VALUES.npy holds the voxels as array[i, j, k] = voxel (i0 + i, j0 + j, k0 + k); SPEC.json is
{"index_origin": [i0, j0, k0], "index_to_world": 4 x 4 rows}, OpenVDB's matrix acting on row
vectors [i j k 1]. Voxels equal to the background (0) stay inactive, as OpenVDB keeps them.
"""

import json
import sys

import numpy as np
import pyopenvdb as vdb


def main() -> None:
    path, values_path, spec_path = sys.argv[1:4]
    values = np.load(values_path).astype(np.float32)
    with open(spec_path, encoding="utf-8") as file:
        spec = json.load(file)
    grid = vdb.FloatGrid()
    grid.copyFromArray(values, ijk=tuple(int(i) for i in spec["index_origin"]))
    grid.gridClass = vdb.GridClass.FOG_VOLUME
    grid.name = "density"
    grid.transform = vdb.createLinearTransform(spec["index_to_world"])
    vdb.write(path, grids=[grid])


if __name__ == "__main__":
    main()
