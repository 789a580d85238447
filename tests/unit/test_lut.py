"""`vkvol.lut`: a colour ramp's stops baked into the LUT the job carries (entry k at
u = (k + 0.5) / N, linear between stops, clamped), and ramps read from an image (the middle row
of an EXR, or of an integer TIFF decoded from sRGB)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import tifffile
from support.images import write_exr
from support.jobs import job_dict
from support.luts import lut_of
from support.paths import SCENES
from vkvol.lut import LUT_SIZE, bake_gradient, stops_from_image
from vkvol.scene import DEFAULT_FIRE_GRADIENT, SceneError, load_scene


def test_lut_two_stops_is_linear_in_u() -> None:
    lut = bake_gradient([[0, 0, 0, 0, 0], [1, 1, 2, 3, 1]])
    assert lut.shape == (LUT_SIZE, 4)
    u = (np.arange(LUT_SIZE) + 0.5) / LUT_SIZE
    np.testing.assert_allclose(lut, u[:, None] * np.array([1, 2, 3, 1]), rtol=0, atol=1e-15)


def test_lut_known_entries() -> None:
    stops = [[0.25, 1, 0, 0, 1], [0.5, 0, 1, 0, 0.5], [0.75, 0, 0, 4, 0]]
    lut = bake_gradient(stops)
    # Entry 0 (u = 0.5/256) and 63 (u = 63.5/256 < 0.25) clamp to the first stop.
    np.testing.assert_array_equal(lut[0], [1, 0, 0, 1])
    np.testing.assert_array_equal(lut[63], [1, 0, 0, 1])
    # Entry 64: u = 64.5/256, 0.5/64 of the way from the first stop to the second.
    w = (64.5 / 256 - 0.25) / 0.25
    np.testing.assert_allclose(lut[64], [1 - w, w, 0, 1 - 0.5 * w], atol=1e-15)
    # Entry 128: u = 128.5/256, just past the middle stop towards the last.
    w = (128.5 / 256 - 0.5) / 0.25
    np.testing.assert_allclose(lut[128], [0, 1 - w, 4 * w, 0.5 * (1 - w)], atol=1e-15)
    # Entry 160: u = 160.5/256 = 0.626953125, w = 0.5078125 exactly.
    np.testing.assert_allclose(lut[160], [0, 0.4921875, 2.03125, 0.24609375], atol=1e-15)
    # Past the last stop: clamped.
    np.testing.assert_array_equal(lut[192], [0, 0, 4, 0])
    np.testing.assert_array_equal(lut[255], [0, 0, 4, 0])


def test_lut_size_and_dtype() -> None:
    lut = bake_gradient(DEFAULT_FIRE_GRADIENT, size=16)
    assert lut.shape == (16, 4)
    assert lut.dtype == np.float64
    assert np.all(np.isfinite(lut))


def test_lut_rejects_bad_stops() -> None:
    with pytest.raises(ValueError, match="increase strictly"):
        bake_gradient([[0.5, 1, 1, 1, 1], [0.5, 0, 0, 0, 0]])
    with pytest.raises(ValueError, match="rows"):
        bake_gradient([[0, 1, 1, 1]])
    with pytest.raises(ValueError, match="at least 2"):
        bake_gradient(DEFAULT_FIRE_GRADIENT, size=1)


def test_an_exr_ramp_becomes_the_fireball_gradient(tmp_path: Path) -> None:
    width = 8
    row = np.stack(
        [
            np.linspace(4, 0, width),
            np.linspace(2, 0, width),
            np.zeros(width),
            np.linspace(1, 0, width),
        ],
        axis=-1,
    )
    image = np.repeat(row[None], 3, axis=0)  # 3 rows, the middle one is read
    image[0] = image[2] = 9.0  # rows that must not be read
    write_exr(tmp_path / "ramp.exr", image)
    scene = load_scene(SCENES / "fireball.toml", [f'volume.gradient="{tmp_path / "ramp.exr"}"'])
    # One stop per pixel of the middle row, at the pixel's centre.
    expected_stops = [[(i + 0.5) / width, *row[i]] for i in range(width)]
    assert len(scene.volume.gradient) == width
    for stop, expected_stop in zip(scene.volume.gradient, expected_stops, strict=True):
        assert stop == pytest.approx(expected_stop)
    lut = np.array(job_dict(scene, "fireball", tmp_path / "job")["luts"]["gradient"])
    # Texel centres of the LUT between pixel centres interpolate the row linearly.
    u = (np.arange(256) + 0.5) / 256
    centres = (np.arange(width) + 0.5) / width
    expected = np.stack([np.interp(u, centres, row[:, c]) for c in range(4)], axis=-1)
    assert np.allclose(lut, expected, atol=1e-6)
    # ... and the job's LUT is the contract's LUT of those stops.
    np.testing.assert_allclose(lut, lut_of(scene.volume.gradient), rtol=0, atol=1e-12)


def test_an_integer_tiff_ramp_is_srgb_decoded(tmp_path: Path) -> None:
    rgba = np.array([[[0, 0, 0, 255], [188, 255, 128, 255], [255, 255, 255, 0]]], dtype=np.uint8)
    tifffile.imwrite(tmp_path / "ramp.tif", rgba, photometric="rgb", extrasamples=["unassalpha"])
    stops = stops_from_image(tmp_path / "ramp.tif")
    assert [s[0] for s in stops] == pytest.approx([1 / 6, 0.5, 5 / 6])
    assert stops[1][1] == pytest.approx(0.5029, abs=1e-4)  # sRGB 188 decodes to linear 0.5029
    assert stops[1][4] == pytest.approx(1.0)  # alpha is not decoded
    assert stops[2][4] == 0.0


def test_unreadable_ramp_images_are_named(tmp_path: Path) -> None:
    (tmp_path / "ramp.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    with pytest.raises(SceneError) as error:
        load_scene(SCENES / "fireball.toml", [f'volume.gradient="{tmp_path / "ramp.png"}"'])
    assert "volume.gradient" in str(error.value)
    assert "a ramp image must be .exr or .tif/.tiff" in str(error.value)
    with pytest.raises(SceneError) as error:
        load_scene(SCENES / "fireball.toml", ['volume.gradient="no-such-ramp.exr"'])
    assert "volume.gradient" in str(error.value) and "file not found" in str(error.value)
