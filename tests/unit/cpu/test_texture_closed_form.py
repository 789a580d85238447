"""The closed form of a texture volume without a ramp (`vkvol.cpu.closed_form.texture_depth`):
the trilinear filter is a cubic in t between planes of voxel centres, so 2-point Gauss per piece
is exact. Checked against the homogeneous box (a texture of ones), against an exact integral of a
voxel ramp, against step-doubling fp64 integration, and on a sheet of density thinner than any
step, which step doubling misses and the closed form does not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from vkvol.cpu.closed_form import NoClosedFormError, closed_form_image, closed_form_refusal
from vkvol.cpu.reference import integrated_reference
from vkvol.scene import parse_scene
from vkvol.sweep.references import reference_method

BOUNDS = [[-1.0, -0.7, -0.5], [1.0, 0.8, 0.6]]


def _scene(tmp_path: Path, voxels: np.ndarray, **extra: object) -> object:
    """A texture scene of `voxels` (z, y, x), f32, absorption over white, 24 x 20 pixels."""
    voxels.astype("<f4").tofile(tmp_path / "v.raw")
    volume = {
        "kind": "texture", "file": "v.raw", "dims": list(voxels.shape[::-1]), "type": "f32",
        "bounds": BOUNDS, "density": 2.5,
    }  # fmt: skip
    raw = {
        "camera": {"eye": [0.7, 0.4, 3.0], "target": [0.0, 0.0, 0.0], "fov_y_deg": 40},
        "image": {"width": 24, "height": 20},
        "volume": volume,
        "render": {"mode": "absorption"},
    }
    for key, value in extra.items():
        section, name = key.split("__")
        raw.setdefault(section, {})[name] = value
    return parse_scene(raw, "<test>", base_dir=tmp_path)


def test_a_texture_of_ones_is_the_homogeneous_box(tmp_path: Path) -> None:
    texture = _scene(tmp_path, np.ones((5, 6, 7)))
    raw = {
        "camera": {"eye": [0.7, 0.4, 3.0], "target": [0.0, 0.0, 0.0], "fov_y_deg": 40},
        "image": {"width": 24, "height": 20},
        "volume": {"kind": "homogeneous-box", "bounds": BOUNDS, "density": 2.5},
        "render": {"mode": "absorption"},
    }
    box = parse_scene(raw, "<box>")
    got, want = closed_form_image(texture), closed_form_image(box)
    assert want[..., 3].max() > 0.5
    assert np.max(np.abs(got - want)) < 1e-6  # both exact; float32 images


def test_a_voxel_ramp_integrates_exactly(tmp_path: Path) -> None:
    """Voxels x_i = i + 1 along x: between the outer voxel centres the filter is linear in x,
    clamped outside them, so a ray along x through the whole box has the optical depth
    density * (x-integral of the clamped line), here by hand."""
    n = 8
    voxels = np.broadcast_to(np.arange(1.0, n + 1.0), (3, 3, n)).copy()
    scene = _scene(tmp_path, voxels)
    scene.camera.eye = [-5.0, 0.05, 0.05]
    scene.camera.target = [0.0, 0.05, 0.05]
    scene.image.width, scene.image.height = 1, 1
    width = BOUNDS[1][0] - BOUNDS[0][0]
    h = width / n
    # The first and last half voxels hold their centre's value; the line between them is the
    # mean of the two ends over the rest.
    integral = h / 2 * 1.0 + h / 2 * n + (width - h) * (1.0 + n) / 2
    transmittance = float(closed_form_image(scene)[0, 0, 0])
    assert transmittance == pytest.approx(np.exp(-2.5 * integral), rel=1e-6)


def test_the_closed_form_agrees_with_step_doubling(tmp_path: Path) -> None:
    voxels = np.random.default_rng(3).random((7, 9, 12))
    scene = _scene(tmp_path, voxels, render__mode="emission-absorption", volume__color=[1, 0.5, 2])
    exact = closed_form_image(scene)
    converged = integrated_reference(scene, tolerance=1e-5)
    assert exact[..., 3].max() > 0.5
    assert np.max(np.abs(exact - converged.image)) < 1e-4


def test_a_sheet_thinner_than_any_step_is_not_missed(tmp_path: Path) -> None:
    """One voxel of 1024 along x holds density, so a ray along x meets a hat of half-width one
    voxel (2/1024): step doubling puts its 64 and 128 midpoint samples all outside it, sees no
    change and stops at a transmittance of exactly 1; the closed form has the hat's integral."""
    n = 1024
    voxels = np.zeros((2, 2, n))
    voxels[:, :, n // 2] = 1.0  # its centre at x = 1/1024, between the samples of 64 and 128
    scene = _scene(tmp_path, voxels)
    scene.camera.eye = [-5.0, 0.05, 0.05]
    scene.camera.target = [0.0, 0.05, 0.05]
    scene.image.width, scene.image.height = 1, 1
    voxel = 2.0 / n
    exact = float(closed_form_image(scene)[0, 0, 0])
    assert exact == pytest.approx(np.exp(-2.5 * voxel), rel=1e-6)
    assert integrated_reference(scene, tolerance=1e-3).image[0, 0, 0] == 1.0


def test_which_scenes_have_a_closed_form(tmp_path: Path) -> None:
    plain = _scene(tmp_path, np.ones((2, 2, 2)))
    assert closed_form_refusal(plain) is None
    assert reference_method(plain, "auto") == "closed-form"
    ramp = [[0.0, 1.0, 1.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0, 1.0]]
    ramped = _scene(tmp_path, np.ones((2, 2, 2)), volume__ramp=ramp)
    assert "volume.ramp" in str(closed_form_refusal(ramped))
    assert reference_method(ramped, "auto") == "fp64"
    with pytest.raises(NoClosedFormError, match="volume.ramp: a transfer function"):
        closed_form_image(ramped)
