"""The slab test's hard cases on the device (shaders/probes/ray_box.comp.glsl): signed zeros,
planes, ulps, corners, edges, degenerate boxes, denormals, NaN and Inf, far offsets, and random
rays aimed at edges and corners, each against the fp64 slab test."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..cpu.slab import T_LIMIT, intersect_box
from .probe import F32, CaseResult, run_probe

__all__ = ["MAX_RANDOM_RAYS", "random_edge_rays", "ray_box_cases", "ray_box_suite"]

# The random rays are made, sent to the device and checked against the fp64 slab test all at
# once: about 470 bytes of host memory per ray at the peak (0.5 GB for 10^6), and 80 bytes of
# device buffers.
MAX_RANDOM_RAYS = 1_000_000


def _pack(o: npt.ArrayLike, d: npt.ArrayLike, lo: npt.ArrayLike, hi: npt.ArrayLike) -> np.ndarray:
    rows = [
        np.broadcast_to(np.asarray(v, dtype=F32), (len(np.atleast_2d(o)), 3))
        for v in (o, d, lo, hi)
    ]
    n = len(rows[0])
    packed = np.zeros((n, 16), dtype=F32)
    for k, v in enumerate(rows):
        packed[:, 4 * k : 4 * k + 3] = v
    return packed


def ray_box_cases(rng: np.random.Generator, random_rays: int) -> dict[str, np.ndarray]:
    """Named groups of cases, each (n, 16) float32: origin, dir, box_min, box_max."""
    one_up = np.nextafter(F32(1), F32(np.inf))
    groups: dict[str, list[np.ndarray]] = {}

    def add(
        name: str, o: Sequence[float], d: Sequence[float], lo=(-1, -1, -1), hi=(1, 1, 1)
    ) -> None:
        groups.setdefault(name, []).append(_pack([o], [d], [lo], [hi])[0])

    zeros = (F32(0.0), F32(-0.0))
    for axis in range(3):
        for sx in zeros:
            for sy in zeros:
                for sign in (1.0, -1.0):
                    d = [sx, sy]
                    d.insert(axis, sign)
                    for label, value in (
                        ("inside the slab", 0.3),
                        ("on its min plane", -1.0),
                        ("on its max plane", 1.0),
                        ("one ulp outside", float(one_up)),
                    ):
                        o = [value, value]
                        o.insert(axis, -5.0 * sign)
                        add(f"signed-zero direction, origin {label}", o, d)
    corner = (1.0, 1.0, 1.0)
    for d in ((-1, -1, -1), (1, 1, 1), (-1, 0, 0), (0, -1, 0), (-0.0, -0.0, -1), (1, -1, 0)):
        add("origin on a corner", corner, d)
    add("ray along an edge", (1, 1, 5), (0, 0, -1))
    add("ray along an edge", (-1, 1, -5), (0, -0.0, 1))
    add("ray in a face plane", (1, 0.3, 5), (0, 0, -1))
    add("ray in a face plane", (0.2, -1, -3), (0.1, 0, 1))
    add("zero-thickness box", (-3, 0.1, 0.2), (1, 0, 0), (0, -1, -1), (0, 1, 1))
    add("zero-thickness box", (-3, -2, 0.2), (1, 0.7, 0.05), (0, -1, -1), (0, 1, 1))
    add("origin inside (t_near clamps to 0)", (0.1, 0.2, 0.3), (0.3, -0.5, 0.8))
    add("box behind the ray", (0, 0, 5), (0, 0, 1))
    add("box behind the ray", (3, 3, 3), (0.5, 0.5, 0.7))
    for denormal in (1e-40, -1e-39, 1.4e-45):
        add("denormal direction components", (-5, 0.3, -0.2), (1, denormal, denormal))
        add("denormal direction components", (0.3, -5, 0.2), (-denormal, 1, 0.0))
    nan, inf = float("nan"), float("inf")
    for bad in (nan, inf, -inf):
        add("NaN or Inf in the ray", (bad, 0, 5), (0, 0, -1))
        add("NaN or Inf in the ray", (0, 0, 5), (0, bad, -1))
        add("NaN or Inf in the ray", (0, 0, 5), (bad, bad, bad))
    for offset in (1e4, 1e5, 1e6, 1e7):
        lo = (offset, offset, offset)
        hi = (offset + 1, offset + 1, offset + 1)
        for target in ((0.5, 0.5, 0.5), (0.0, 0.5, 0.5), (1.0, 1.0, 0.5), (0.99, 0.01, 0.5)):
            t = np.add(lo, target)
            add("box offset by 1e4 to 1e7, size 1", (0, 0, 0), t / np.linalg.norm(t), lo, hi)
    # t_near and t_far one ulp apart: rays that just clip a corner of the unit box.
    for k in range(1, 9):
        eps = k * 6e-8
        add("t_near and t_far about one ulp apart", (-5, 1 - eps, 0), (1, 0, 0.2 * eps))
        add("t_near and t_far about one ulp apart", (1 - eps, 5, 1 - eps), (0.0, -1, 0.0))
    packed = {name: np.stack(rows) for name, rows in groups.items()}
    if random_rays:
        packed["random rays aimed at edges and corners"] = random_edge_rays(rng, random_rays)
    return packed


def random_edge_rays(rng: np.random.Generator, n: int) -> np.ndarray:
    """Rays from random origins at points within a few ulps of the boxes' edges and corners."""
    centre = rng.uniform(-10, 10, size=(n, 3))
    half = rng.uniform(0.01, 5, size=(n, 3))
    lo, hi = (centre - half).astype(F32), (centre + half).astype(F32)
    pick = rng.integers(0, 2, size=(n, 3)).astype(bool)
    target = np.where(pick, hi, lo).astype(np.float64)
    # On an edge (one free axis) or at a corner.
    free = rng.integers(-1, 3, size=n)
    for axis in range(3):
        on = free == axis
        target[on, axis] = rng.uniform(lo[on, axis], hi[on, axis])
    ulps = rng.integers(-4, 5, size=(n, 3))
    target = (target.astype(F32) + ulps * np.spacing(np.abs(target).astype(F32))).astype(F32)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    distance = rng.uniform(1, 20, size=(n, 1))
    origin = (target - direction * distance).astype(F32)
    d = (target.astype(np.float64) - origin.astype(np.float64)).astype(F32)
    packed = np.zeros((n, 16), dtype=F32)
    packed[:, 0:3], packed[:, 4:7], packed[:, 8:11], packed[:, 12:15] = origin, d, lo, hi
    return packed


def ray_box_suite(runner: Path, random_rays: int, validation: bool) -> list[CaseResult]:
    if not 0 <= random_rays <= MAX_RANDOM_RAYS:
        raise ValueError(f"random_rays {random_rays}: must be 0 to {MAX_RANDOM_RAYS}")
    rng = np.random.default_rng(20261212)
    groups = ray_box_cases(rng, random_rays)
    everything = np.concatenate(list(groups.values()))
    results = run_probe(runner, "ray_box", everything, validation)
    rows: list[CaseResult] = []
    start = 0
    for name, cases in groups.items():
        out = results[start : start + len(cases)]
        start += len(cases)
        c = cases.astype(np.float64)
        hit, t_near, t_far = intersect_box(c[:, 0:3], c[:, 4:7], c[:, 8:11], c[:, 12:15], T_LIMIT)
        gpu_hit = out[:, 0] > 0.5
        false_misses = int(np.sum(hit & ~gpu_hit))
        false_hits = int(np.sum(~hit & gpu_hit))
        nan_outputs = int(np.sum(~np.isfinite(out)))
        # Distances of the hits both agree on, relative to max(t, 1); t_far capped like the
        # reference (a ray parallel to every slab it is inside has t_far = FLT_MAX).
        both = hit & gpu_hit
        gpu_far = np.minimum(out[:, 2].astype(np.float64), T_LIMIT)
        t_error = 0.0
        if both.any():
            near_error = np.abs(out[both, 1] - t_near[both]) / np.maximum(t_near[both], 1.0)
            far_error = np.abs(gpu_far[both] - t_far[both]) / np.maximum(t_far[both], 1.0)
            t_error = float(max(near_error.max(), far_error.max()))
        measured = (
            f"{len(cases)} rays, {false_misses} false misses, {nan_outputs} NaN outputs, "
            f"{false_hits} false hits ({false_hits / len(cases):.2e}), t error {t_error:.1e}"
        )
        bound = "0 false misses, 0 NaN, t error <= 1e-5"
        passed = false_misses == 0 and nan_outputs == 0 and t_error <= 1e-5
        if name == "NaN or Inf in the ray":
            bound, passed = "every ray a miss, 0 NaN", passed and not gpu_hit.any()
        if name.startswith("origin inside"):
            bound, passed = bound + ", t_near = 0", passed and bool(np.all(out[:, 1] == 0))
        rows.append(CaseResult("ray-box", name, measured, bound, passed))
    return rows
