"""A small sweep summary over real EXR and PNG frames, for the report tests: frames that differ
per point and per pixel, their previews converted independently of the report code, and the
front and recommendation computed as `vkvol sweep` does."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from PIL import Image
from vkvol.report import PointResult, SweepSummary
from vkvol.sweep import cheapest_within, pareto_front

from .images import write_exr

W, H = 16, 12
F32 = npt.NDArray[np.float32]

# Per point: GPU ms and FLIP (one exactly 0: a point identical to the reference).
TIMES_FLIPS = [(5.0, 0.08), (9.0, 0.02), (12.5, 0.004), (20.0, 0.0), (30.0, 0.01), (40.0, 0.05)]


def frame(number: int, width: int = W, height: int = H) -> F32:
    """A premultiplied RGBA frame that differs per frame and per pixel (so that a block put in
    the wrong place or flipped is caught): alpha 0.25 + 0.1 * number, the first two columns
    alpha 0 with emission left in rgb, as an additive volume has."""
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    alpha = np.full((height, width), 0.25 + 0.1 * number, dtype=np.float32)
    colour = np.array([0.9, 0.5, 0.2], dtype=np.float32) * (0.5 + 0.08 * number)
    rgb = colour * alpha[..., None] + (0.002 * x + 0.0005 * y)[..., None]
    alpha[:, :2] = 0.0
    rgb[:, :2] = 0.03 * (number + 1)
    return np.concatenate([rgb, alpha[..., None]], axis=-1).astype(np.float32)


def srgb8_straight(premultiplied: F32) -> npt.NDArray[np.uint8]:
    """The preview conversion, written out independently of the module."""
    rgba = premultiplied.astype(np.float64)
    a = rgba[..., 3:4]
    rgb = np.where(a > 0, rgba[..., :3] / np.where(a > 0, a, 1), rgba[..., :3])
    rgb = np.clip(rgb, 0, 1)
    srgb = np.where(rgb <= 0.0031308, 12.92 * rgb, 1.055 * rgb ** (1 / 2.4) - 0.055)
    out = np.concatenate([srgb, np.clip(a, 0, 1)], axis=-1)
    return np.round(out * 255).astype(np.uint8)


def make_summary(
    out_dir: Path,
    params: dict[str, list[Any]],
    scene: str = "scenes/fireball.toml",
    budget: float = 0.01,
    sizes: dict[int, tuple[int, int]] | None = None,
) -> SweepSummary:
    """A grid sweep over `params` with real frames under out_dir/points, its front and
    recommendation computed as `vkvol sweep` does."""
    keys = list(params)
    points = []
    for index, combo in enumerate(itertools.product(*params.values())):
        name = f"p{index:04d}"
        gpu_ms, flip = TIMES_FLIPS[index % len(TIMES_FLIPS)]
        width, height = (sizes or {}).get(index, (W, H))
        pixels = frame(index, width, height)
        write_exr(out_dir / "points" / f"{name}.exr", pixels)
        Image.fromarray(srgb8_straight(pixels), "RGBA").save(out_dir / "points" / f"{name}.png")
        points.append(
            PointResult(
                index=index,
                name=name,
                values=dict(zip(keys, combo, strict=True)),
                series="compute+jitter" if index % 2 else "compute",
                technique="compute",
                gpu_ms=gpu_ms + index * 1e-3,
                gpu_ms_runs=[gpu_ms, gpu_ms + 0.1, gpu_ms - 0.1],
                cpu_ms=gpu_ms * 3,
                samples=W * H * 64,
                samples_per_second=W * H * 64 / (gpu_ms / 1e3),
                rmse=flip / 2,
                max_abs=flip * 3,
                flip=flip,
                exr=f"points/{name}.exr",
                png=f"points/{name}.png",
                shader_hash=f"sh{index}",
                key=f"k{index}",
                resumed=index == 1,
            )
        )
    table = [{"gpu_ms": p.gpu_ms, "flip": p.flip} for p in points]
    return SweepSummary(
        scene=scene,
        device="llvmpipe (LLVM 15.0.6, 256 bits)",
        driver="Mesa 23.2.1",
        params=keys,
        zip=False,
        repeat=3,
        budget_metric="flip",
        budget=budget,
        reference="fp64 integration, 512 steps",
        reference_exr="reference.exr",
        points=points,
        skipped=['point 9 (render.technique = "slices"): slices cannot jitter'],
        failed=["point 10 (render.steps=99999): the driver cut the loops of 64 invocation(s)"],
        pareto=pareto_front(table),
        recommended=cheapest_within(table, budget),
    )


# time 3 x steps 2 x jitter 1: six points in two groups of three frames.
GRID = {"volume.time": [0.0, 0.5, 1.0], "render.steps": [16, 32], "render.jitter": [True]}
