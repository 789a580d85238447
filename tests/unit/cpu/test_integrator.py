"""`vkvol.cpu.reference.integrated_reference`: the fp64 integrator converges to its tolerance on
a procedural volume, ports the Lambert term of baked gradients, and refuses a scene it cannot
integrate (a user's GLSL volume function) saying why."""

from __future__ import annotations

import numpy as np
import pytest
from support.paths import SCENES
from vkvol.cpu.assets import volume_assets
from vkvol.cpu.closed_form import NoClosedFormError
from vkvol.cpu.reference import INTEGRATED_KINDS, integrated_reference, march_scene, not_integrable
from vkvol.scene import load_scene

SMALL = ["image.width=40", "image.height=40", "volume.time=12.5"]


def test_the_fp64_integrator_converges_to_its_tolerance() -> None:
    scene = load_scene(SCENES / "fireball.toml", SMALL)
    converged = integrated_reference(scene, tolerance=1e-3)
    assert converged.change <= 1e-3
    assert converged.image[..., 3].max() > 0.9  # a real fireball, not an empty box
    assert np.isfinite(converged.image).all()


def test_a_texture_lit_through_baked_gradients_has_their_lambert_term() -> None:
    """The smoke lit through its baked gradients is integrated with Lambert's term (the shader's
    match at equal steps is tested on the device): it darkens the sides turned from the light."""
    assert "texture" in INTEGRATED_KINDS
    small = ["image.width=12", "image.height=12", "lighting.shadow_steps=0"]
    lambert = load_scene(SCENES / "smoke-texture.toml", [*small, "volume.gradients=true"])
    assert not_integrable(lambert) is None
    flat = load_scene(SCENES / "smoke-texture.toml", [*small, "volume.gradients=false"])
    with_term = march_scene(lambert, 16, volume_assets(lambert))
    without = march_scene(flat, 16, volume_assets(flat))
    assert np.all(with_term[..., :3] <= without[..., :3] + 1e-12)  # a factor in [0, 1]
    assert np.max(without[..., :3] - with_term[..., :3]) > 0.01
    assert np.array_equal(with_term[..., 3], without[..., 3])  # the light, not the medium


def test_a_user_volume_has_no_fp64_reference() -> None:
    scene = load_scene(SCENES / "user-volume.toml")
    with pytest.raises(NoClosedFormError, match=r"volume.kind = 'user'.*the fp64 integrator ports"):
        integrated_reference(scene)
