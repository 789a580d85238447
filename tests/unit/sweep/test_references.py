"""What a sweep's points are scored against (`vkvol.sweep.references`): the point's scene with the
approximations dropped (jitter, early exit, the technique) and its steps, converged shadow rays
where it has lighting, and the method: the closed form, else the fp64 integrator (lit scenes
too, and opaque geometry read from EXR images), else a converged render."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.paths import SCENES
from vkvol.scene import SceneError, load_scene
from vkvol.sweep import (
    reference_scene,
)
from vkvol.sweep.references import reference_method

FIREBALL = SCENES / "fireball.toml"


def test_the_reference_scene_drops_only_the_approximations() -> None:
    point = load_scene(
        FIREBALL,
        ["render.jitter=true", "render.early_exit=0.9", "render.steps=16", "volume.density=2.5"],
    )
    reference = reference_scene(point, 512, str(FIREBALL))
    assert reference.render.technique == "compute" and reference.render.steps == 512
    assert not reference.render.jitter and reference.render.early_exit is None
    assert reference.volume.density == 2.5  # what the image depends on stays
    assert reference.camera == point.camera and reference.volume.gradient == point.volume.gradient


def test_a_shadowed_reference_has_converged_shadow_rays() -> None:
    smoke = SCENES / "smoke-texture.toml"
    point = load_scene(smoke, ["lighting.shadow_steps=1"])
    reference = reference_scene(point, 256, str(smoke), shadow_steps=64)
    assert reference.lighting is not None and reference.lighting.shadow_steps == 64
    assert reference_scene(point, 256, str(smoke)).lighting.shadow_steps == 1  # type: ignore[union-attr]


LIT = ["lighting.direction=[1.0, 0.8, 0.25]", "lighting.shadow_steps=16"]


@pytest.mark.parametrize(
    ("scene", "sets", "method"),
    [
        ("analytic/sphere.toml", [], "closed-form"),
        ("homogeneous-box.toml", LIT, "fp64"),  # its closed form is unlit: integrated
        ("fireball.toml", [], "fp64"),
        ("fireball.toml", LIT, "fp64"),  # scattered light and shadow rays are ported
        ("smoke-texture.toml", [], "fp64"),
        ("smoke-texture.toml", ["volume.gradients=true"], "fp64"),  # Lambert's term ported
        ("box-cut-by-plane.toml", [], "closed-form"),  # the chord cut at the plane
        ("fireball.toml", ["geometry.planes=[[0.0, 1.0, 0.0, 0.5]]"], "fp64"),
        ("user-volume.toml", [], "converged"),
    ],
)
def test_auto_picks_the_most_exact_reference(scene: str, sets: list[str], method: str) -> None:
    assert reference_method(load_scene(SCENES / scene, sets), "auto") == method


def test_a_declared_reference_that_cannot_be_made_says_why(tmp_path: Path) -> None:
    user = load_scene(SCENES / "user-volume.toml")
    with pytest.raises(SceneError, match=r'"fp64": .* the fp64 integrator ports .*use "converged"'):
        reference_method(user, "fp64")
    png = tmp_path / "depth.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n")  # a PNG's signature: the scene takes it by name
    floor = load_scene(FIREBALL, [f'geometry.depth_image="{png}"'])
    geometry = r"geometry.depth_image = depth.png: the fp64 integrator reads EXR images only"
    with pytest.raises(SceneError, match=rf'"fp64": {geometry}; use "converged"'):
        reference_method(floor, "fp64")
    assert reference_method(floor, "auto") == "converged"
    lit = load_scene(SCENES / "fireball.toml", LIT)
    with pytest.raises(SceneError, match=r'"closed-form": volume.kind = .fireball. has none'):
        reference_method(lit, "closed-form")
    assert reference_method(lit, "fp64") == "fp64"


def test_a_geometry_image_that_is_not_a_readable_exr_falls_back_to_converged(
    tmp_path: Path,
) -> None:
    broken = tmp_path / "depth.exr"
    broken.write_bytes(b"v/1\x01 not an EXR")  # EXR's magic number, then nothing it can read
    scene = load_scene(FIREBALL, [f'geometry.depth_image="{broken}"'])
    assert reference_method(scene, "auto") == "converged"
    with pytest.raises(SceneError, match=r"depth.exr: cannot be read as an EXR"):
        reference_method(scene, "fp64")
