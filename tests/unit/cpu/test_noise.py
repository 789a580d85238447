"""`vkvol.cpu.noise.improved_noise`: Perlin's Improved Noise in fp64 (the reference values of
his Java code), vectorised, zero on the lattice, and periodic with any period dividing 256."""

from __future__ import annotations

import numpy as np
import pytest
from vkvol.cpu.noise import improved_noise
from vkvol.interface import interface


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((3.14, 42.0, 7.0), 0.13691995878400012),
        ((-4.2, 10.0, 6.0), 0.14208000000000043),
        ((1.4142, 1.2589, 2.718), -0.1724566381498836),
    ],
)
def test_reference_values(point: tuple[float, float, float], expected: float) -> None:
    assert abs(float(improved_noise(*point)) - expected) <= 1e-12


def test_noise_is_vectorised_and_zero_on_the_lattice() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-300, 300, size=(3, 1000))
    values = improved_noise(*points)
    assert values.shape == (1000,) and values.dtype == np.float64
    one_by_one = [float(improved_noise(*p)) for p in points.T[:20]]
    np.testing.assert_array_equal(values[:20], one_by_one)
    assert np.abs(values).max() <= 1.1 and values.std() > 0.1
    lattice = rng.integers(-500, 500, size=(3, 50)).astype(np.float64)
    np.testing.assert_array_equal(improved_noise(*lattice), 0.0)
    # The full period is the reference noise, which repeats every 256 cells.
    np.testing.assert_array_equal(improved_noise(*points, period=256), values)
    np.testing.assert_allclose(improved_noise(*(points + 256.0)), values, rtol=0, atol=1e-12)


@pytest.mark.parametrize("period", [1, 4, 8, 16, 64])
def test_periodic_noise_repeats(period: int) -> None:
    rng = np.random.default_rng(period)
    x, y, z = rng.uniform(-20, 20, size=(3, 2000))
    base = improved_noise(x, y, z, period)
    for shifted in [(x + period, y, z), (x, y - period, z), (x, y, z + 3 * period)]:
        np.testing.assert_allclose(improved_noise(*shifted, period), base, rtol=0, atol=1e-12)
    if period < 256:
        assert not np.allclose(base, improved_noise(x, y, z)), "a shorter period is other noise"


def test_the_interfaces_mean_of_abs_noise_is_the_noises() -> None:
    # What an unresolved octave stands in for (VKVOL_FEATURE_OCTAVE_LIMIT): the mean of |noise|
    # over the period, here over 400,000 uniform points (standard error 2.5e-4).
    points = np.random.default_rng(1).uniform(0.0, 256.0, size=(400_000, 3))
    mean = float(np.abs(improved_noise(points[:, 0], points[:, 1], points[:, 2])).mean())
    assert abs(mean - interface().constant("kNoiseMeanAbs")) < 1e-3, mean
