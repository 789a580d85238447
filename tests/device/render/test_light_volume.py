"""The light-transmittance volume (`lighting.light_volume`, VKVOL_FEATURE_LIGHT_VOLUME): a light
pass marches the shadow ray from every voxel centre of a grid over the bounds once per image,
and the marcher reads the grid trilinearly instead of marching a shadow ray from every sample.
It is absent when off, converges to the shadow rays' image as the grid is refined (on every
technique), counts its samples, lifts the shadow rays' loop budget on lavapipe, and is refused
where it cannot mean anything."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.paths import SCENES
from support.runner import RenderScene
from support.scenes import box_raw, only_problem
from vkvol.job.build import LIGHT_PASS_SOURCE
from vkvol.job.defines import shader_defines
from vkvol.metrics import compare
from vkvol.scene import load_scene

SMALL = ["image.width=64", "image.height=64"]
LIT = ["lighting.direction=[1.0, 0.8, 0.25]", "lighting.ambient=0.1", "lighting.shadow_steps=16"]


def test_the_feature_is_absent_when_off(render_scene: RenderScene) -> None:
    lit = load_scene(SCENES / "fireball.toml", LIT)
    assert "VKVOL_FEATURE_LIGHT_VOLUME" not in shader_defines(lit)
    off = load_scene(SCENES / "fireball.toml", [*LIT, "lighting.light_volume=false"])
    assert "VKVOL_FEATURE_LIGHT_VOLUME" not in shader_defines(off)
    on = load_scene(SCENES / "fireball.toml", [*LIT, "lighting.light_volume=32"])
    assert shader_defines(on)["VKVOL_FEATURE_LIGHT_VOLUME"] == "1"
    # Off, the job names the technique's shader alone and asks for no light volume.
    render = render_scene(SCENES / "fireball.toml", *SMALL, "render.steps=8", *LIT)
    image = json.loads((render.out_dir / "job.json").read_text())["images"][0]
    assert LIGHT_PASS_SOURCE not in json.dumps(image["shader"]["source"])
    assert image["lighting"]["light_volume"] == 0


@pytest.mark.parametrize("technique", ["compute", "fragment", "slices"])
def test_it_converges_to_the_shadow_rays_as_the_grid_is_refined(
    render_scene: RenderScene, technique: str
) -> None:
    """The same eye samples and shadow steps, the shadows read from grids of 8, 16 and 32 voxels
    and 64 (bounded): the error against a shadow ray per sample falls with each refinement."""
    sets = [*SMALL, "render.steps=48", f"render.technique={technique}", *LIT]
    rays = render_scene(SCENES / "fireball.toml", *sets).pixels()
    errors = []
    for size in (8, 16, 32, 64):
        grid = render_scene(SCENES / "fireball.toml", *sets, f"lighting.light_volume={size}")
        errors.append(compare(rays, grid.pixels()))
    rmse = [e.rmse for e in errors]
    assert rmse[0] > rmse[1] > rmse[2] > rmse[3], rmse
    assert rmse[0] > 1e-3, "an 8-voxel grid must differ visibly, or the test checks nothing"
    assert errors[3].rmse < 2e-3 and errors[3].flip < 0.01, errors[3]


def test_a_light_volume_on_a_texture_volume(render_scene: RenderScene) -> None:
    """The lit smoke (its own 24 shadow steps): the light pass samples the 3D texture as the
    shadow rays do."""
    sets = [*SMALL, "render.steps=48"]
    rays = render_scene(SCENES / "smoke-texture.toml", *sets).pixels()
    grid = render_scene(SCENES / "smoke-texture.toml", *sets, "lighting.light_volume=64").pixels()
    error = compare(rays, grid)
    assert error.rmse < 4e-3 and error.flip < 0.02, error


def test_the_light_pass_samples_are_counted(render_scene: RenderScene) -> None:
    """Samples = the eye samples + one shadow ray of shadow_steps per voxel, the grid 20 voxels
    along the box's longest axis and rounded on the others (a 2 x 1 x 0.5 box: 20 x 10 x 5)."""
    raw_sets = [*SMALL, "render.steps=32", "volume.bounds=[[-1, -0.5, -0.25], [1, 0.5, 0.25]]"]
    unshadowed = render_scene(
        SCENES / "fireball.toml", *raw_sets, "lighting.direction=[0.0, 1.0, 0.0]"
    )
    grid = render_scene(
        SCENES / "fireball.toml",
        *raw_sets,
        "lighting.direction=[0.0, 1.0, 0.0]",
        "lighting.shadow_steps=12",
        "lighting.light_volume=20",
    )
    assert grid.entry().samples - unshadowed.entry().samples == 20 * 10 * 5 * 12


def test_it_renders_what_shadow_rays_would_cut_on_lavapipe(render_scene: RenderScene) -> None:
    """256 eye steps with 512-step shadow rays need about 256 x (128 + 2048) loop iterations per
    pixel, past lavapipe's 65535 (refused before rendering); with a light volume each pixel and
    each voxel stays within it."""
    sets = [*SMALL, "render.steps=256", *LIT, "lighting.shadow_steps=512"]
    render = render_scene(SCENES / "fireball.toml", *sets, "lighting.light_volume=16")
    assert render.entry().samples > 16**3 * 512
    pixels = render.pixels()
    assert np.isfinite(pixels).all() and pixels[..., 3].max() > 0.5


def test_it_needs_shadow_rays() -> None:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0], "light_volume": 32}
    line = only_problem(raw)
    assert "lighting.light_volume = 32" in line and "set shadow_steps" in line, line


@pytest.mark.parametrize(
    ("value", "message"),
    [(1, "must be >= 2"), (True, "true is not a size"), (100000, "must be <= 256")],
)
def test_a_size_it_cannot_use_is_refused(value: object, message: str) -> None:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0], "shadow_steps": 8, "light_volume": value}
    line = only_problem(raw)
    assert "lighting.light_volume = " in line and message in line, line
