"""Steps sized by the max grid's majorant, measured offline before any shader has them: the
unlit smoke (its voxels as f32) marched in fp64 on the CPU, uniform count stepping against
majorant steps, samples per image against the mean FLIP from the fp64 reference.

Majorant steps: in each coarse cell of the max grid (the runner's skipping grid, blocks of
`MAX_GRID_BLOCK` voxels with the filter's apron) a step of `dtau / (density * the cell's max)`,
at most to the cell's exit, each sample at its segment's midpoint; an empty cell is crossed in
one jump. Samples stand in for GPU time (each is one trilinear fetch); the shader's traversal
would add its own cost, which only a shader version can measure.

    .venv/bin/python bench/majorant_offline.py [--size 128] [--out bench/out/majorant]

Prints one line per setting. Not a test, and not part of `make bench`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))

import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402
from vkvol.bake.grids import max_grid  # noqa: E402
from vkvol.cpu.assets import volume_assets  # noqa: E402
from vkvol.cpu.integrator import composite, march_rays, ray_chords  # noqa: E402
from vkvol.cpu.reference import integrated_reference, scene_view  # noqa: E402
from vkvol.cpu.volumes import volume_samples  # noqa: E402
from vkvol.metrics import compare  # noqa: E402
from vkvol.scene import load_scene  # noqa: E402

Array = npt.NDArray[np.float64]
SMOKE = ROOT / "bench" / "scenes" / "smoke-unlit.toml"
MAX_ITERATIONS = 4096  # steps of one ray, far above what any setting here takes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=128, help="image width and height")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "majorant")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    voxels = args.out / "smoke64-f32.raw"
    raw = np.fromfile(ROOT / "scenes" / "data" / "smoke64.raw", dtype=np.uint8)
    (raw.astype("<f4") / 255.0).tofile(voxels)
    sets = [f"image.width={args.size}", f"image.height={args.size}",
            f'volume.file="{voxels}"', 'volume.type="f32"']  # fmt: skip
    scene = load_scene(SMOKE, sets)
    assets = volume_assets(scene)
    view = scene_view(scene, assets)

    def volume(points: Array) -> tuple[Array, Array]:
        return volume_samples(scene.volume, points, assets)

    reference = integrated_reference(scene, tolerance=1e-3).image.astype(np.float32)
    eye, d, t_near, span = ray_chords(view)
    crossing = span > 0
    dirs, start, chord = d[crossing], t_near[crossing], span[crossing]
    assert assets.voxels is not None
    grid = max_grid(assets.voxels.astype(np.float32)) * scene.volume.density  # (z, y, x)
    cells = np.array(grid.shape[::-1])
    cell_size = (view.box_max - view.box_min) / cells

    def flip(state: Array) -> float:
        full = np.zeros((view.height * view.width, 4))
        full[crossing] = state
        image = composite(view, full).reshape(view.height, view.width, 4).astype(np.float32)
        return compare(reference, image, "hdr").flip

    def majorant(dtau: float) -> tuple[Array, int]:
        t, end = start.copy(), start + chord
        radiance, depth = np.zeros((len(chord), 3)), np.zeros(len(chord))
        samples = 0
        for _ in range(MAX_ITERATIONS):
            rays = np.flatnonzero(t < end - 1e-12)
            if len(rays) == 0:
                break
            p = eye + (t[rays, None] + 1e-9) * dirs[rays]
            cell = np.clip(np.floor((p - view.box_min) / cell_size).astype(int), 0, cells - 1)
            low = view.box_min + cell * cell_size
            with np.errstate(divide="ignore", invalid="ignore"):
                t0, t1 = (low - eye) / dirs[rays], (low + cell_size - eye) / dirs[rays]
            leave = np.maximum(t0, t1)
            leave = np.min(np.where(np.isfinite(leave), leave, np.inf), axis=1)
            to_exit = np.minimum(leave, end[rays]) - t[rays]
            bound = grid[cell[:, 2], cell[:, 1], cell[:, 0]]
            with np.errstate(divide="ignore"):
                step = np.where(bound > 0, np.minimum(dtau / bound, to_exit), to_exit)
            step = np.maximum(step, 1e-7)
            marched = bound > 0
            rows, segment = rays[marched], step[marched]
            if len(rows):
                sigma, colour = volume(eye + (t[rows] + 0.5 * segment)[:, None] * dirs[rows])
                optical = sigma * segment
                radiance[rows] += (np.exp(-depth[rows]) * -np.expm1(-optical))[:, None] * colour
                depth[rows] += optical
                samples += len(rows)
            t[rays] += step
        return np.concatenate([radiance, depth[:, None]], axis=1), samples

    print(f"unlit smoke, f32 voxels, {args.size}x{args.size}; samples and mean FLIP")
    for steps in (8, 16, 24, 32, 48, 64, 96, 128):
        state = march_rays(eye, dirs, start, chord, steps, volume)
        print(f"uniform {steps:4d} steps  {steps * len(chord):9d}  {flip(state):.4f}", flush=True)
    for dtau in (1.0, 0.5, 0.3, 0.2, 0.1, 0.05, 0.03):
        state, samples = majorant(dtau)
        print(f"majorant dtau {dtau:<5g}  {samples:9d}  {flip(state):.4f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
