"""Colour ramps from an image: the middle row of an EXR or TIFF becomes the gradient's stops."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenEXR
import pytest
import tifffile
from support import SCENES, job_dict
from vkvol.lut import bake_gradient, stops_from_image
from vkvol.scene import SceneError, load_scene


def write_exr(path: Path, rgba: np.ndarray) -> None:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGBA": rgba.astype(np.float32)}) as exr:
        exr.write(str(path))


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
    assert scene.volume.gradient[0] == pytest.approx([0.5 / width, 4.0, 2.0, 0.0, 1.0])
    lut = np.array(job_dict(scene, "fireball", tmp_path / "job")["luts"]["gradient"])
    # Texel centres of the LUT between pixel centres interpolate the row linearly.
    u = (np.arange(256) + 0.5) / 256
    centres = (np.arange(width) + 0.5) / width
    expected = np.stack([np.interp(u, centres, row[:, c]) for c in range(4)], axis=-1)
    assert np.allclose(lut, expected, atol=1e-6)
    assert np.allclose(lut, bake_gradient(scene.volume.gradient))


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
