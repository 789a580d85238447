"""`vkvol.cpu.reference.integrated_reference`: the fp64 integrator converges to its tolerance on
a procedural volume, and a scene it cannot integrate (a Lambert term from baked gradients) is
refused saying why."""

from __future__ import annotations

import numpy as np
import pytest
from support.paths import SCENES
from vkvol.cpu.closed_form import NoClosedFormError
from vkvol.cpu.reference import INTEGRATED_KINDS, integrated_reference
from vkvol.scene import load_scene

SMALL = ["image.width=40", "image.height=40", "volume.time=12.5"]


def test_the_fp64_integrator_converges_to_its_tolerance() -> None:
    scene = load_scene(SCENES / "fireball.toml", SMALL)
    converged = integrated_reference(scene, tolerance=1e-3)
    assert converged.change <= 1e-3
    assert converged.image[..., 3].max() > 0.9  # a real fireball, not an empty box
    assert np.isfinite(converged.image).all()


def test_a_texture_lit_through_baked_gradients_has_no_fp64_reference() -> None:
    """The integrator ports single scattering with shadow rays, not the baked gradients' Lambert
    term: the smoke lit through its gradients has no reference, and the error says so."""
    assert "texture" in INTEGRATED_KINDS
    scene = load_scene(SCENES / "smoke-texture.toml", ["volume.gradients=true"])
    with pytest.raises(NoClosedFormError, match=r"volume.gradients: .* Lambert"):
        integrated_reference(scene)
