"""`vkvol.metrics`: the error metrics on images with known answers: RMSE, max abs, PSNR,
relative MSE, NaN and Inf counts, FLIP computed the way its mode says (HDR-FLIP on the linear
values with the reference first, LDR-FLIP on the 8-bit sRGB encodings), and the heatmap."""

from __future__ import annotations

import math
from pathlib import Path

import flip_evaluator
import numpy as np
import numpy.typing as npt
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
    _, flip, _ = flip_evaluator.evaluate(ref, np.ascontiguousarray(test), "HDR")
    assert e.flip == float(flip) and 0 < e.flip < 1


def gradient_image() -> npt.NDArray[np.float32]:
    """An HDR image (values up to 2) with structure in every channel."""
    y, x = np.mgrid[0:48, 0:64].astype(np.float32)
    return np.stack([x / 32, y / 24, 0.5 + 0 * x], axis=-1).astype(np.float32)


def noisy(image: npt.NDArray[np.float32], scale: float, sigma: float, seed: int) -> npt.NDArray:
    rng = np.random.default_rng(seed)
    return np.clip(scale * image + rng.normal(0, sigma, image.shape), 0, None).astype(np.float32)


def test_hdr_flip_is_flip_evaluators_hdr_mode_with_the_reference_first() -> None:
    """HDR-FLIP picks its exposures from the reference: a compare that swapped its images or
    used LDR-FLIP would give another number."""
    ref = gradient_image()
    test = noisy(ref, 1.5, 0.02, seed=5)  # brighter than the reference, so order matters
    _, hdr, _ = flip_evaluator.evaluate(ref, test, "HDR")
    _, swapped, _ = flip_evaluator.evaluate(test, ref, "HDR")
    _, ldr, _ = flip_evaluator.evaluate(ref, test, "LDR")
    assert abs(swapped - hdr) > 0.01 and abs(ldr - hdr) > 0.1, (hdr, swapped, ldr)
    assert compare(ref, test, "hdr").flip == float(hdr)
    assert compare(ref, test).flip == float(hdr), "hdr is the default"


def test_ldr_flip_compares_the_8_bit_srgb_previews() -> None:
    ref, test = gradient_image(), noisy(gradient_image(), 1.0, 0.05, seed=6)

    def preview(linear: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        x = np.clip(linear, 0, 1)  # sRGB's transfer function (IEC 61966-2-1), 8 bits
        encoded = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
        return (np.round(encoded * 255) / 255).astype(np.float32)

    _, expected, _ = flip_evaluator.evaluate(preview(ref), preview(test), "LDR")
    assert compare(ref, test, "ldr").flip == pytest.approx(float(expected), rel=1e-6)
    assert compare(ref, test, "ldr").flip != pytest.approx(compare(ref, test, "hdr").flip)


def test_more_error_gives_more_flip() -> None:
    ref = gradient_image()
    flips = [compare(ref, noisy(ref, 1.0, sigma, seed=7)).flip for sigma in (0.005, 0.05, 0.3)]
    assert 0 < flips[0] < flips[1] < flips[2] < 1, flips


def test_a_black_reference_is_compared_as_ldr() -> None:
    """HDR-FLIP has no exposure range for a black reference: the test is clamped and compared
    with LDR-FLIP instead (and the call returns)."""
    black = np.zeros((16, 16, 3), dtype=np.float32)
    test = noisy(gradient_image()[:16, :16], 1.0, 0.0, seed=8)
    _, expected, _ = flip_evaluator.evaluate(black, np.clip(test, 0, 1), "LDR")
    assert compare(black, test).flip == float(expected) > 0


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
