"""Analytic media against their closed forms (the tests' oracle: chords by clipping, the
smooth shapes by quadrature along them): midpoint sampling is exact on the linear ramp, O(h^2)
on the quadratic ramp and the Gaussian, and within one step per crossing on the discontinuous
sphere (grazing rays included) and step edge."""

from __future__ import annotations

import numpy as np
import pytest
from support.oracle import analytic_optical_depth, chord, scene_rays
from support.paths import SCENES
from support.runner import RenderScene
from vkvol.scene import load_scene

ANALYTIC = SCENES / "analytic"


def exact_depth(scene: object) -> np.ndarray:
    """tau per pixel of an analytic scene, from the oracle."""
    volume = scene.volume  # type: ignore[attr-defined]
    eye, directions = scene_rays(scene)
    return analytic_optical_depth(
        volume.shape, volume.density, volume.width, eye, directions, *volume.bounds
    )


def depths(render_scene: RenderScene, shape: str, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(tau measured on the device, tau in closed form) per pixel."""
    rendered = render_scene(ANALYTIC / f"{shape}.toml", f"render.steps={steps}")
    got = rendered.pixels()[..., 0].astype(np.float64)  # white background: rgb = T
    scene = load_scene(ANALYTIC / f"{shape}.toml", [f"render.steps={steps}"])
    return -np.log(got), exact_depth(scene)


def step_length(shape: str, steps: int) -> np.ndarray:
    scene = load_scene(ANALYTIC / f"{shape}.toml")
    lo, hi = (np.array(c) for c in scene.volume.bounds)
    eye, d = scene_rays(scene)
    t0, t1 = chord(eye, d, lo, hi)
    return np.maximum(t1 - t0, 0.0) / steps


def test_the_linear_ramp_is_exact(render_scene: RenderScene) -> None:
    for steps in (1, 7, 128):
        measured, exact = depths(render_scene, "linear-ramp", steps)
        assert (exact > 0.5).sum() > 500
        assert np.max(np.abs(np.exp(-measured) - np.exp(-exact)) / np.exp(-exact)) < 2e-5


def test_the_quadratic_ramp_converges_as_h_squared(render_scene: RenderScene) -> None:
    scene = load_scene(ANALYTIC / "quadratic-ramp.toml")
    lo, hi = (np.array(c) for c in scene.volume.bounds)
    eye, d = scene_rays(scene)
    t0, t1 = chord(eye, d, lo, hi)
    length = np.maximum(t1 - t0, 0.0)
    rate_x = d[..., 0] / ((hi[0] - lo[0]) / 2)
    errors = []
    for steps in (16, 64):
        measured, exact = depths(render_scene, "quadratic-ramp", steps)
        # The midpoint rule's error for sigma (a + b t)^2 is chord h^2 f'' / 24, f'' = 2 sigma b^2.
        predicted = scene.volume.density * rate_x**2 * length**3 / (12 * steps**2)
        error = exact - measured
        assert np.all(np.abs(error - predicted) <= 0.02 * predicted + 5e-6)  # + fp32 rounding
        errors.append(np.abs(error).max())
    assert 14 < errors[0] / errors[1] < 18  # h / 4 gives error / 16


@pytest.mark.parametrize("shape", ["sphere", "step-edge"])
def test_discontinuous_media_are_within_a_step(render_scene: RenderScene, shape: str) -> None:
    steps = 256
    measured, exact = depths(render_scene, shape, steps)
    density = load_scene(ANALYTIC / f"{shape}.toml").volume.density
    bound = density * step_length(shape, steps) + 2e-6
    assert np.all(np.abs(measured - exact) <= bound)
    if shape == "sphere":
        grazing = (exact > 0) & (exact < 0.2 * exact.max())
        assert grazing.sum() > 20  # rays near the silhouette are part of the check


def test_the_gaussian_blob_converges(render_scene: RenderScene) -> None:
    coarse, exact = depths(render_scene, "gaussian", 16)
    fine, _ = depths(render_scene, "gaussian", 128)
    assert np.max(np.abs(np.exp(-fine) - np.exp(-exact))) < 2e-5
    assert np.abs(coarse - exact).max() > 20 * np.abs(fine - exact).max()
