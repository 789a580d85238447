"""The marcher against the closed form: a homogeneous absorbing box, T = exp(-density * chord).

The reference is computed here in fp64 from the scene file and the conventions of
docs/job-format.md alone, never from pipeline code, so a mistake in either shows up.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from conftest import RenderScene
from support import SCENES

SCENE = SCENES / "homogeneous-box.toml"
RGB_RELATIVE_TOLERANCE = 1e-5
ALPHA_ABSOLUTE_TOLERANCE = 1e-5


Array = npt.NDArray[np.float64]


def reference(scene: dict[str, Any]) -> tuple[Array, Array, Array]:
    """For an absorption-mode homogeneous box: the expected RGBA image, the chord length per
    pixel, and the signed overlap t_far - max(t_near, 0) (negative: by how much a ray misses)."""
    width, height = scene["image"]["width"], scene["image"]["height"]
    camera = scene["camera"]
    eye = np.array(camera["eye"], dtype=np.float64)
    target = np.array(camera["target"], dtype=np.float64)
    up = np.array(camera.get("up", [0.0, 1.0, 0.0]), dtype=np.float64)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    tan_half = np.tan(np.radians(camera["fov_y_deg"]) / 2.0)
    aspect = width / height

    # Pixel (i, j) through its centre; row j = 0 at the top.
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    u = (i + 0.5) / width
    v = (j + 0.5) / height
    direction = (
        forward
        + ((2.0 * u - 1.0) * tan_half * aspect)[..., None] * right
        + ((1.0 - 2.0 * v) * tan_half)[..., None] * true_up
    )
    direction /= np.linalg.norm(direction, axis=-1, keepdims=True)

    # Slabs in fp64; no component of these directions is zero, so the divisions are finite.
    low, high = (np.array(b, dtype=np.float64) for b in scene["volume"]["bounds"])
    assert np.all(direction != 0.0)
    t0 = (low - eye) / direction
    t1 = (high - eye) / direction
    t_near = np.minimum(t0, t1).max(axis=-1)
    t_far = np.maximum(t0, t1).min(axis=-1)
    overlap = t_far - np.maximum(t_near, 0.0)
    chord = np.maximum(0.0, overlap)

    transmittance = np.exp(-scene["volume"]["density"] * chord)
    background = np.array(scene["render"]["background"], dtype=np.float64)
    expected = np.empty((height, width, 4))
    expected[..., :3] = transmittance[..., None] * background[:3]
    expected[..., 3] = 1.0 - transmittance
    return expected, chord, overlap


def load_raw(path: Path) -> dict[str, Any]:
    with open(path, "rb") as file:
        return tomllib.load(file)


def compare(pixels: npt.NDArray[np.float32], expected: npt.NDArray[np.float64]) -> None:
    assert pixels.shape == expected.shape, f"image {pixels.shape}, expected {expected.shape}"
    got = pixels.astype(np.float64)
    assert np.all(np.isfinite(got))
    rgb_error = np.abs(got[..., :3] - expected[..., :3]) / expected[..., :3]
    alpha_error = np.abs(got[..., 3] - expected[..., 3])
    worst_rgb = tuple(int(x) for x in np.unravel_index(np.argmax(rgb_error), rgb_error.shape))
    worst_alpha = tuple(int(x) for x in np.unravel_index(np.argmax(alpha_error), alpha_error.shape))
    assert rgb_error.max() <= RGB_RELATIVE_TOLERANCE, (
        f"rgb relative error {rgb_error.max():.3g} at (row, col, channel) {worst_rgb}: got "
        f"{got[worst_rgb]:.9g}, expected {expected[worst_rgb]:.9g}; "
        f"{np.count_nonzero(rgb_error > RGB_RELATIVE_TOLERANCE)} values over tolerance"
    )
    assert alpha_error.max() <= ALPHA_ABSOLUTE_TOLERANCE, (
        f"alpha error {alpha_error.max():.3g} at (row, col) {worst_alpha}: got "
        f"{got[worst_alpha][3]:.9g}, expected {expected[worst_alpha][3]:.9g}; "
        f"{np.count_nonzero(alpha_error > ALPHA_ABSOLUTE_TOLERANCE)} pixels over tolerance"
    )


def test_reference_has_hits_and_misses() -> None:
    # Guards the test itself: a scene where every ray hits (or misses) could not catch much.
    expected, chord, _ = reference(load_raw(SCENE))
    hit = chord > 0.0
    assert 0.1 < hit.mean() < 0.8, hit.mean()
    assert chord.max() > 1.0, "some rays cross the box deeply"
    assert len(np.unique(np.round(chord[hit], 3))) > 100, "chords vary"
    assert not hit[:, -1].any() and not hit[-1, :].any(), "the box is off the view axis"
    assert expected[..., 3].max() > 0.5


def test_homogeneous_box_matches_closed_form(render_scene: RenderScene) -> None:
    raw = load_raw(SCENE)
    rendered = render_scene(SCENE)
    expected, chord, overlap = reference(raw)
    pixels = rendered.pixels()
    compare(pixels, expected)
    # Rays that clearly miss are exactly the background with zero alpha, no stray attenuation.
    clear_miss = overlap < -1e-3
    assert clear_miss.any() and (chord > 0.0).any()
    background = np.array(raw["render"]["background"], dtype=np.float32)
    np.testing.assert_array_equal(
        pixels[clear_miss][:, :3],
        np.broadcast_to(background[:3], (np.count_nonzero(clear_miss), 3)),
    )
    np.testing.assert_array_equal(pixels[clear_miss][:, 3], 0.0)
    image = rendered.image()
    assert (image["width"], image["height"]) == (raw["image"]["width"], raw["image"]["height"])


def test_density_override_follows_the_formula(render_scene: RenderScene) -> None:
    raw = load_raw(SCENE)
    density = 0.35
    assert density != raw["volume"]["density"]
    rendered = render_scene(SCENE, f"volume.density={density}", "image.width=200")
    raw["volume"]["density"] = density
    raw["image"]["width"] = 200
    expected, chord, _ = reference(raw)
    pixels = rendered.pixels()
    compare(pixels, expected)
    # The optical depth is linear in density: -log(T) / chord is the density everywhere.
    deep = chord > 0.8
    transmittance = pixels[deep][:, 0].astype(np.float64) / raw["render"]["background"][0]
    np.testing.assert_allclose(-np.log(transmittance) / chord[deep], density, rtol=1e-4)
    assert rendered.image()["metadata"]["volume"]["density"] == density
