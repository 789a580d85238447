"""What a sweep's points are scored against (`vkvol.sweep.references`): the point's scene with the
approximations dropped (jitter, early exit, the technique) and its steps, and converged shadow
rays where it has lighting."""

from __future__ import annotations

from support.paths import SCENES
from vkvol.scene import load_scene
from vkvol.sweep import (
    reference_scene,
)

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
