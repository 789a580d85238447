"""The marcher against the closed form: a homogeneous absorbing box, T = exp(-density x chord).

The reference is the tests' oracle (support.oracle: the camera and the chord from the scene
conventions of docs/job-format.md alone), never pipeline code, so a mistake in either shows up.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from support.images import assert_plausible
from support.oracle import absorbing_box_image, transmittance_error
from support.paths import SCENES
from support.runner import RenderScene

SCENE = SCENES / "homogeneous-box.toml"
RGB_RELATIVE_TOLERANCE = 1e-5
ALPHA_ABSOLUTE_TOLERANCE = 1e-5

Array = npt.NDArray[np.float64]


def reference(scene: dict[str, Any]) -> tuple[Array, Array, Array]:
    """For an absorption-mode homogeneous box (a raw scene): the expected RGBA image, the chord
    length per pixel, and the signed overlap t_exit - t_enter (negative: by how much a ray
    misses)."""
    camera, image, volume = scene["camera"], scene["image"], scene["volume"]
    expected, overlap = absorbing_box_image(
        camera["eye"], camera["target"], camera.get("up", [0.0, 1.0, 0.0]), camera["fov_y_deg"],
        image["width"], image["height"], volume["bounds"], volume["density"],
        scene["render"]["background"],
    )  # fmt: skip
    return expected, np.maximum(0.0, overlap), overlap


def load_raw(path: Path) -> dict[str, Any]:
    with open(path, "rb") as file:
        return tomllib.load(file)


def compare(pixels: npt.NDArray[np.float32], expected: Array) -> None:
    error = transmittance_error(pixels, expected, RGB_RELATIVE_TOLERANCE, ALPHA_ABSOLUTE_TOLERANCE)
    assert error is None, error


def test_the_reference_has_hits_and_misses() -> None:
    # Guards the test itself: a scene where every ray hits (or misses) could not catch much.
    expected, length, _ = reference(load_raw(SCENE))
    hit = length > 0.0
    assert 0.1 < hit.mean() < 0.8, hit.mean()
    assert length.max() > 1.0, "some rays cross the box deeply"
    assert len(np.unique(np.round(length[hit], 3))) > 100, "chords vary"
    assert not hit[:, -1].any() and not hit[-1, :].any(), "the box is off the view axis"
    assert expected[..., 3].max() > 0.5


def test_homogeneous_box_matches_closed_form(render_scene: RenderScene) -> None:
    raw = load_raw(SCENE)
    rendered = render_scene(SCENE)
    expected, length, overlap = reference(raw)
    pixels = rendered.pixels()
    assert_plausible(pixels, background=raw["render"]["background"])
    compare(pixels, expected)
    # Rays that clearly miss are exactly the background with zero alpha, no stray attenuation.
    clear_miss = overlap < -1e-3
    assert clear_miss.any() and (length > 0.0).any()
    background = np.array(raw["render"]["background"], dtype=np.float32)
    np.testing.assert_array_equal(
        pixels[clear_miss][:, :3],
        np.broadcast_to(background[:3], (np.count_nonzero(clear_miss), 3)),
    )
    np.testing.assert_array_equal(pixels[clear_miss][:, 3], 0.0)
    entry = rendered.entry()
    assert (entry.width, entry.height) == (raw["image"]["width"], raw["image"]["height"])


def test_density_override_follows_the_formula(render_scene: RenderScene) -> None:
    raw = load_raw(SCENE)
    density = 0.35
    assert density != raw["volume"]["density"]
    rendered = render_scene(SCENE, f"volume.density={density}", "image.width=200")
    raw["volume"]["density"] = density
    raw["image"]["width"] = 200
    expected, length, _ = reference(raw)
    pixels = rendered.pixels()
    compare(pixels, expected)
    # The optical depth is linear in density: -log(T) / chord is the density everywhere.
    deep = length > 0.8
    transmittance = pixels[deep][:, 0].astype(np.float64) / raw["render"]["background"][0]
    np.testing.assert_allclose(-np.log(transmittance) / length[deep], density, rtol=1e-4)
    assert rendered.entry().metadata["volume"]["density"] == density
