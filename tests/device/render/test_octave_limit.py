"""Only the noise a sample can resolve (`render.octave_limit`, VKVOL_FEATURE_OCTAVE_LIMIT): the
procedural volumes' turbulence leaves out the octaves finer than the limit's sample spacings. It
is absent when off, leaves the image bit for bit as it was wherever the spacing resolves every
octave (so it converges to the reference as the steps are refined), and at a long spacing sums
the octaves it resolves and the others at their mean, as the fp64 port of that does."""

from __future__ import annotations

import numpy as np
import pytest
from support.paths import SCENES
from support.runner import RenderScene
from vkvol.cpu.filters import ramp
from vkvol.cpu.integrator import march
from vkvol.cpu.noise import turbulence
from vkvol.cpu.reference import integrated_reference, scene_view
from vkvol.cpu.volumes import VolumeAssets, bounds_of, box_coordinates, noise_offset
from vkvol.interface import interface
from vkvol.job.defines import shader_defines
from vkvol.metrics import compare
from vkvol.scene import load_scene

SMALL = ["image.width=64", "image.height=64"]
LIT = ["lighting.direction=[1.0, 0.8, 0.25]", "lighting.shadow_steps=16"]


def test_the_feature_is_absent_when_off() -> None:
    plain = load_scene(SCENES / "fireball.toml")
    limited = load_scene(SCENES / "fireball.toml", ["render.octave_limit=2"])
    assert "VKVOL_FEATURE_OCTAVE_LIMIT" not in shader_defines(plain)
    assert shader_defines(limited)["VKVOL_FEATURE_OCTAVE_LIMIT"] == "1"
    off = load_scene(SCENES / "fireball.toml", ["render.octave_limit=false"])
    assert "VKVOL_FEATURE_OCTAVE_LIMIT" not in shader_defines(off)


@pytest.mark.parametrize("scene", ["fireball", "explosion"])
@pytest.mark.parametrize("lit", [False, True], ids=["unlit", "lit"])
def test_fine_spacings_keep_every_octave_bit_for_bit(
    render_scene: RenderScene, scene: str, lit: bool
) -> None:
    # 512 steps over a chord of at most 2 sqrt(3) box units: spacing <= 0.0068, so with the
    # limit at 2 spacings and noise_freq 2 the finest resolved octave is log2(1 / 0.027) > 5,
    # more than the scene's 4; the shadow rays' 16 steps resolve log2(1 / 0.9) > 0 only.
    sets = [*SMALL, "render.steps=512", *(LIT if lit else [])]
    plain = render_scene(SCENES / f"{scene}.toml", *sets).pixels()
    limited = render_scene(SCENES / f"{scene}.toml", *sets, "render.octave_limit=2").pixels()
    if lit:
        # The shadow rays are coarser: their own octaves are limited, so the light differs.
        assert np.abs(plain - limited).max() > 1e-4
        unshadowed = [*SMALL, "render.steps=512", "lighting.direction=[1.0, 0.8, 0.25]"]
        plain = render_scene(SCENES / f"{scene}.toml", *unshadowed).pixels()
        limited = render_scene(
            SCENES / f"{scene}.toml", *unshadowed, "render.octave_limit=2"
        ).pixels()
    np.testing.assert_array_equal(limited, plain)


def test_a_long_spacing_keeps_the_unresolved_octaves_mean(render_scene: RenderScene) -> None:
    """At 16 steps a limit of 64 spacings resolves one octave (the count is clamped to 1): the
    shader then sums it and the other three at the mean of |noise| (0.2203 each, over their
    scale), which is the fp64 fireball with that turbulence, at the same samples."""
    sets = [*SMALL, "render.steps=16"]
    limited = render_scene(SCENES / "fireball.toml", *sets, "render.octave_limit=64").pixels()
    scene = load_scene(SCENES / "fireball.toml", sets)
    volume = scene.volume
    lo, hi = bounds_of(volume, VolumeAssets())
    offset = noise_offset(volume.time, volume.time_scale)
    rest = interface().constant("kNoiseMeanAbs") * (1 / 2 + 1 / 4 + 1 / 8)

    def one_octave_and_the_mean(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = box_coordinates(points, lo, hi)
        detail = turbulence(p * volume.noise_freq, offset, 1) + rest
        rgba = ramp(volume.gradient, (np.linalg.norm(p, axis=1) + detail * volume.noise_amp)
                    * volume.distance_scale)  # fmt: skip
        return volume.density * rgba[:, 3], rgba[:, :3]

    expected = march(scene_view(scene, VolumeAssets()), one_octave_and_the_mean, 16)
    assert np.abs(limited - expected).max() < 2e-5
    four = render_scene(SCENES / "fireball.toml", *sets).pixels()
    assert np.abs(limited - four).max() > 0.05


def test_it_converges_to_the_reference_as_the_steps_are_refined(
    render_scene: RenderScene,
) -> None:
    scene = load_scene(SCENES / "fireball.toml", SMALL)
    reference = integrated_reference(scene, tolerance=1e-3).image.astype(np.float32)
    errors = []
    for steps in (16, 64, 256):
        sets = [*SMALL, f"render.steps={steps}", "render.octave_limit=2"]
        errors.append(compare(reference, render_scene(SCENES / "fireball.toml", *sets).pixels()))
    rmse = [e.rmse for e in errors]
    assert rmse[0] > rmse[1] > rmse[2], rmse
    assert errors[2].flip < 0.01, errors[2]
