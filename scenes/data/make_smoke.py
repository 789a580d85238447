"""Writes smoke64.raw beside this file: a deterministic 64^3 u8 puff of smoke (x fastest).

A few overlapping soft Gaussian blobs make the puff's shape; turbulence from vkvol's baked,
tileable Improved Noise (vkvol.bake.noise_texture, the asset `vkvol bake --noise` writes)
erodes its edges into wisps. Run it with the project's Python:

    .venv/bin/python scenes/data/make_smoke.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "pipeline"))

from vkvol.bake import noise_texture  # noqa: E402

N = 64
OUT = HERE / "smoke64.raw"
# Billows of the puff, (centre x, y, z, radius) in the volume's [-1, 1] coordinates, and weight:
# a rounded heap, wider at the top, the way rising smoke spreads.
BLOBS = [
    (0.00, -0.40, 0.00, 0.35, 1.00),
    (-0.40, -0.16, 0.14, 0.30, 0.90),
    (0.40, -0.14, -0.11, 0.32, 0.90),
    (-0.07, 0.16, 0.07, 0.40, 1.00),
    (-0.43, 0.40, -0.14, 0.27, 0.85),
    (0.38, 0.43, 0.16, 0.28, 0.85),
    (0.03, 0.65, -0.07, 0.26, 0.80),
]


def smoke() -> np.ndarray:
    c = (np.arange(N) + 0.5) / N * 2.0 - 1.0
    z, y, x = np.meshgrid(c, c, c, indexing="ij")
    shape = np.zeros((N, N, N))
    for cx, cy, cz, radius, weight in BLOBS:
        r2 = (x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2
        shape = np.maximum(shape, weight * np.exp(-r2 / (2.0 * radius**2)))
    # Tileable noise of 4, 8 and 16 lattice cells across the volume: signed fractal noise
    # displaces the billows' surfaces, turbulence (|noise|) carves wisps into them.
    n4, n8, n16 = (noise_texture(N, cells).astype(np.float64) for cells in (4, 8, 16))
    fbm = n4 + 0.5 * n8 + 0.25 * n16
    turbulence = np.abs(n8) + 0.5 * np.abs(n16)
    density = shape + 0.25 * fbm - 0.35 * turbulence - 0.35
    # A soft shoulder: zero outside, rising smoothly, saturating inside the puff.
    density = np.clip(density / 0.4, 0.0, 1.0)
    density = density * density * (3.0 - 2.0 * density)
    return np.round(density * 255.0).astype(np.uint8)  # shape (z, y, x): x fastest


def main() -> None:
    voxels = smoke()
    voxels.tofile(OUT)
    print(f"wrote {OUT} ({voxels.nbytes} bytes, {np.count_nonzero(voxels)} non-zero voxels)")


if __name__ == "__main__":
    main()
