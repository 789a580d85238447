"""The error metrics on images with known answers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from vkvol.metrics import compare, linear_to_srgb, write_heatmap


def test_identical_images_have_no_error() -> None:
    image = np.random.default_rng(1).uniform(0, 2, size=(32, 40, 4)).astype(np.float32)
    for kind in ("hdr", "ldr"):
        e = compare(image, image, kind)
        assert e.rmse == 0 and e.max_abs == 0 and e.rel_mse == 0 and e.flip == 0
        assert e.psnr_db == math.inf and e.nan == 0 and e.inf == 0


def test_known_errors() -> None:
    ref = np.full((16, 16, 3), 0.5, dtype=np.float32)
    test = ref.copy()
    test[:8] += 0.1  # half the pixels off by 0.1
    e = compare(ref, test, "hdr")
    assert e.rmse == pytest.approx(math.sqrt(0.5 * 0.01), rel=1e-6)
    assert e.max_abs == pytest.approx(0.1, rel=1e-6)
    assert e.psnr_db == pytest.approx(10 * math.log10(0.25 / 0.005), rel=1e-6)
    assert e.rel_mse == pytest.approx(0.5 * 0.01 / (0.25 + 0.01), rel=1e-6)
    assert 0 < e.flip < 1


def test_nan_and_inf_pixels_are_counted() -> None:
    ref = np.zeros((8, 8, 3), dtype=np.float32)
    test = ref.copy()
    test[0, 0, 1] = np.nan
    test[1, 2] = np.inf
    test[3, 3, 0] = -np.inf
    e = compare(ref, test)
    assert (e.nan, e.inf) == (1, 2)
    assert np.isfinite(e.rmse)


def test_ldr_compares_the_srgb_encoding() -> None:
    assert linear_to_srgb(np.array([0.5]))[0] == pytest.approx(0.7354, abs=1e-4)
    ref = np.full((8, 8, 3), 2.0, dtype=np.float32)
    test = np.full((8, 8, 3), 3.0, dtype=np.float32)
    assert compare(ref, test, "ldr").max_abs == 0  # both clamp to white
    assert compare(ref, test, "hdr").max_abs == pytest.approx(1.0)


def test_heatmap(tmp_path: Path) -> None:
    ref = np.zeros((4, 6, 3), dtype=np.float32)
    test = ref.copy()
    test[0, 0] = 1.0
    test[1, 1] = 0.5
    test[2, 2] = np.nan
    scale = write_heatmap(ref, test, tmp_path / "heat.png")
    assert scale == 1.0
    pixels = np.asarray(Image.open(tmp_path / "heat.png"))
    assert pixels.shape == (4, 6, 3)
    assert tuple(pixels[0, 0]) == (255, 255, 255)
    assert tuple(pixels[3, 5]) == (0, 0, 0)
    assert tuple(pixels[2, 2]) == (255, 0, 255)
    assert pixels[1, 1, 0] == 255 and pixels[1, 1, 2] == 0
