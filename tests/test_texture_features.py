"""A texture scene's baked features: empty-space skipping over the max grid and gradient
lighting, from the scene keys through the bake to the runner."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from conftest import RenderScene
from support import SCENES, job_dict
from vkvol.job.build import GRADIENTS_NAME, SKIP_GRID_NAME, shader_defines
from vkvol.scene import SceneError, load_scene, parse_scene

SMOKE = SCENES / "smoke-texture.toml"


def test_features_bake_their_assets_into_the_job(tmp_path: Path) -> None:
    scene = load_scene(SMOKE, ["volume.empty_space_skipping=true", "volume.gradients=true"])
    defines = shader_defines(scene)
    assert defines["VKVOL_FEATURE_EMPTY_SPACE_SKIP"] == "1"
    assert defines["VKVOL_FEATURE_GRADIENTS"] == "1"
    job = job_dict(scene, "smoke", tmp_path, assets_dir=tmp_path)
    grid, gradients = job["textures"][SKIP_GRID_NAME], job["textures"][GRADIENTS_NAME]
    assert grid["dims"] == [8, 8, 8]  # 64^3 voxels in 8^3 blocks
    assert gradients["dims"] == [64, 64, 64] and gradients["channels"] == 3
    assert (tmp_path / gradients["path"]).stat().st_size == 64**3 * 12
    assert job["images"][0]["volume"]["skip_grid"] == SKIP_GRID_NAME
    assert job["images"][0]["volume"]["gradients"] == GRADIENTS_NAME
    plain = job_dict(load_scene(SMOKE), "smoke", tmp_path, assets_dir=tmp_path)
    assert set(plain["textures"]) == {"volume"}
    assert "VKVOL_FEATURE_EMPTY_SPACE_SKIP" not in shader_defines(load_scene(SMOKE))


@pytest.mark.parametrize(
    "overrides,message",
    [
        (
            ["volume.empty_space_skipping=true", 'render.technique="slices"'],
            'volume.empty_space_skipping = true: not with render.technique = "slices"',
        ),
        (
            ["volume.empty_space_skipping=true", 'render.compositing="classic"'],
            'volume.empty_space_skipping = true: not with render.compositing = "classic"',
        ),
    ],
)
def test_feature_conflicts_are_named(overrides: list[str], message: str) -> None:
    with pytest.raises(SceneError) as error:
        load_scene(SMOKE, overrides)
    assert message in str(error.value)


def test_gradients_need_lighting() -> None:
    raw = tomllib.loads(SMOKE.read_text())
    del raw["lighting"]
    with pytest.raises(SceneError) as error:
        parse_scene(raw, "unlit", ["volume.gradients=true"], base_dir=SMOKE.parent)
    assert "volume.gradients = true: shades the light: it needs a [lighting] table" in str(
        error.value
    )


def test_skipping_renders_the_same_smoke_with_fewer_samples(render_scene: RenderScene) -> None:
    # With a step length the samples stay where they were (with a step count the chord is cut
    # to its occupied cells instead: tests/test_texture_volume.py).
    small = ["image.width=96", "image.height=96", 'render.step_mode="length"']
    small += ["render.step_length=0.02", "render.steps=512"]
    plain = render_scene(SMOKE, *small)
    skipping = render_scene(SMOKE, *small, "volume.empty_space_skipping=true")
    assert skipping.image()["samples"] < plain.image()["samples"]
    difference = abs(skipping.pixels() - plain.pixels()).max()
    assert difference == 0.0


def test_gradient_lighting_renders(render_scene: RenderScene) -> None:
    small = ["image.width=96", "image.height=96"]
    shaded = render_scene(SMOKE, *small, "volume.gradients=true").pixels()
    plain = render_scene(SMOKE, *small).pixels()
    assert abs(shaded[..., 3] - plain[..., 3]).max() == 0.0  # light changes, opacity does not
    assert shaded[..., :3].sum() < plain[..., :3].sum()  # Lambert's cosine only ever darkens
