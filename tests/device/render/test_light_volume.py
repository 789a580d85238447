"""The light-transmittance volume (`lighting.light_volume`, VKVOL_FEATURE_LIGHT_VOLUME): a light
pass sweeps a grid over the bounds away from the light once per image, and the marcher reads the
light's transmittance from it trilinearly instead of marching a shadow ray from every sample.
It is absent when off, converges to the shadow rays' image as the grid is refined (on every
technique, and on a texture volume), sweeps its slices in order for every light direction,
counts its samples, and is refused where it cannot mean anything."""

from __future__ import annotations

import json

import pytest
from support.paths import SCENES
from support.runner import RenderScene
from support.scenes import box_raw, only_problem
from vkvol.interface import interface
from vkvol.job.build import LIGHT_PASS_SOURCE
from vkvol.job.defines import shader_defines
from vkvol.metrics import compare
from vkvol.scene import load_scene

SMALL = ["image.width=64", "image.height=64"]
LIT = ["lighting.direction=[1.0, 0.8, 0.25]", "lighting.ambient=0.1", "lighting.shadow_steps=16"]
GRID = [*LIT, "lighting.shadow_steps=0"]  # the light volume instead of the shadow rays


def test_the_feature_is_absent_when_off(render_scene: RenderScene) -> None:
    lit = load_scene(SCENES / "fireball.toml", LIT)
    assert "VKVOL_FEATURE_LIGHT_VOLUME" not in shader_defines(lit)
    off = load_scene(SCENES / "fireball.toml", [*LIT, "lighting.light_volume=false"])
    assert "VKVOL_FEATURE_LIGHT_VOLUME" not in shader_defines(off)
    on = load_scene(SCENES / "fireball.toml", [*GRID, "lighting.light_volume=32"])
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
        grid = render_scene(SCENES / "fireball.toml", *sets, *GRID, f"lighting.light_volume={size}")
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
    grid = render_scene(
        SCENES / "smoke-texture.toml", *sets, "lighting.shadow_steps=0", "lighting.light_volume=64"
    ).pixels()
    error = compare(rays, grid)
    assert error.rmse < 4e-3 and error.flip < 0.02, error


def test_the_light_pass_samples_are_counted(render_scene: RenderScene) -> None:
    """Samples = the eye samples + VKVOL_LIGHT_VOLUME_STRIDE per voxel, the grid 20 voxels along
    the box's longest axis and rounded on the others (a 2 x 1 x 0.5 box: 20 x 10 x 5)."""
    sets = [*SMALL, "render.steps=32", "volume.bounds=[[-1, -0.5, -0.25], [1, 0.5, 0.25]]",
            "lighting.direction=[0.0, 1.0, 0.0]"]  # fmt: skip
    unshadowed = render_scene(SCENES / "fireball.toml", *sets)
    grid = render_scene(SCENES / "fireball.toml", *sets, "lighting.light_volume=20")
    stride = interface().define("VKVOL_LIGHT_VOLUME_STRIDE")
    assert grid.entry().samples - unshadowed.entry().samples == 20 * 10 * 5 * stride


@pytest.mark.parametrize(
    "direction",
    ["[1, 0.2, 0.1]", "[-1, 0.2, 0.1]", "[0.1, 1, 0.2]", "[0.1, -1, 0.2]", "[0.2, 0.1, 1]",
     "[0.2, 0.1, -1]", "[1, 1, 1]"],
)  # fmt: skip
def test_every_light_direction_sweeps_its_slices_in_order(
    render_scene: RenderScene, direction: str
) -> None:
    """The slices go along the light's largest component (the first on a tie), from the side it
    shines from: a slice read before it is written would leave the shadows wrong, not blurred."""
    sets = [*SMALL, "render.steps=48", f"lighting.direction={direction}", "lighting.ambient=0.1"]
    rays = render_scene(SCENES / "fireball.toml", *sets, "lighting.shadow_steps=32").pixels()
    grid = render_scene(SCENES / "fireball.toml", *sets, "lighting.light_volume=48").pixels()
    # Measured: RMSE 0.9e-3 to 2.6e-3, FLIP 0.005 to 0.013 (the most where the lit side faces
    # away from the camera), falling with the grid in every direction.
    error = compare(rays, grid)
    assert error.rmse < 4e-3 and error.flip < 0.02, error


def test_it_replaces_shadow_rays_not_adds_to_them() -> None:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0], "shadow_steps": 8, "light_volume": 32}
    line = only_problem(raw)
    assert "lighting.light_volume = 32" in line and "set shadow_steps = 0" in line, line


@pytest.mark.parametrize(
    ("value", "message"),
    [(1, "must be >= 2"), (True, "true is not a size"), (100000, "must be <= 256")],
)
def test_a_size_it_cannot_use_is_refused(value: object, message: str) -> None:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0], "light_volume": value}
    line = only_problem(raw)
    assert "lighting.light_volume = " in line and message in line, line
