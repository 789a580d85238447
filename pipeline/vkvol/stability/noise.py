"""Improved Noise on the device (shaders/probes/noise.comp.glsl): Perlin's reference values,
random points against the fp64 port, and turbulence at large times against the unwrapped truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..cpu.noise import improved_noise, turbulence
from ..cpu.volumes import noise_offset
from .probe import F32, CaseResult, run_probe

__all__ = ["PERLIN_REFERENCE", "noise_suite"]

PERLIN_REFERENCE = (
    ((3.14, 42.0, 7.0), 0.13691995878400012),
    ((-4.2, 10.0, 6.0), 0.14208000000000043),
    ((1.4142, 1.2589, 2.718), -0.1724566381498836),
)


def noise_suite(runner: Path, validation: bool) -> list[CaseResult]:
    rows: list[CaseResult] = []
    reference_points = np.array([p for p, _ in PERLIN_REFERENCE], dtype=np.float64)
    rng = np.random.default_rng(7)
    random_points = rng.uniform(-50, 50, size=(2000, 3))
    time_scale = np.array([0.3, 0.7, -0.45])
    times = np.array([0.0, 1.0, 1e2, 1e3, 1e4, 1e5])
    turbulence_points = rng.uniform(-2, 2, size=(len(times), 3))
    points = np.concatenate([reference_points, random_points, turbulence_points])
    offsets = np.zeros_like(points)
    # The host wraps time * time_scale by the noise period in fp64, as the runner does.
    offsets[-len(times) :] = [noise_offset(time, time_scale) for time in times]
    cases = np.zeros((len(points), 8), dtype=F32)
    cases[:, 0:3], cases[:, 4:7] = points, offsets
    out = run_probe(runner, "noise", cases, validation).astype(np.float64)
    for (point, value), result in zip(PERLIN_REFERENCE, out[:3], strict=True):
        error = abs(result[0] - value)
        rows.append(
            CaseResult(
                "noise",
                f"noise{point} = {value}",
                f"{result[0]:.9f}, error {error:.1e}",
                "<= 1e-6",
                bool(error <= 1e-6),
            )
        )
    p32 = cases[3 : 3 + len(random_points), 0:3].astype(np.float64)
    expected = improved_noise(p32[:, 0], p32[:, 1], p32[:, 2])
    error = float(np.max(np.abs(out[3 : 3 + len(random_points), 0] - expected)))
    rows.append(
        CaseResult(
            "noise",
            "2000 random points in [-50, 50]^3 against the fp64 port",
            f"max error {error:.1e}",
            "<= 1e-5",
            bool(error <= 1e-5),
        )
    )
    tp = cases[-len(times) :, 0:3].astype(np.float64)
    for k, time in enumerate(times):
        # The fp64 truth has no wrapping: noise is periodic, so the shader must agree with it.
        truth = turbulence(tp[k : k + 1], time * time_scale, octaves=4, wrap=False)[0]
        got = out[len(points) - len(times) + k, 1]
        error = abs(got - truth)
        rows.append(
            CaseResult(
                "noise",
                f"turbulence at time {time:g}",
                f"error {error:.1e}",
                "<= 1e-3",
                bool(error <= 1e-3),
            )
        )
    return rows
