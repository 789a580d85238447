"""The noise kernels where Numba is not installed (the bundle): the same functions run in the
interpreter give the same bits, and a call too large to run that way asks for Numba by name."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest
from vkvol.cpu import noise, noise_kernels
from vkvol.cpu.noise import improved_noise, permutation, turbulence


@pytest.fixture
def interpreted(monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    """A fresh copy of noise_kernels loaded as if Numba were not installed (the compiled ones
    compiled first, while Numba can still be imported)."""
    one = np.zeros(1)
    noise_kernels.noise_points(one, one, one, 256, permutation(), np.empty(1))
    noise_kernels.turbulence_points(np.zeros((1, 3)), np.zeros((1, 3)), permutation(), np.empty(1))
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` now fails
    spec = importlib.util.find_spec("vkvol.cpu.noise_kernels")
    assert spec is not None and spec.origin is not None
    copy_spec = importlib.util.spec_from_file_location("noise_kernels_interpreted", spec.origin)
    assert copy_spec is not None and copy_spec.loader is not None
    module = importlib.util.module_from_spec(copy_spec)
    copy_spec.loader.exec_module(module)
    return module


def test_the_interpreted_kernels_give_the_compiled_bits(interpreted) -> None:  # type: ignore[no-untyped-def]
    assert noise_kernels.COMPILED and not interpreted.COMPILED
    rng = np.random.default_rng(7)
    x, y, z = (rng.uniform(-300.0, 300.0, 3000) for _ in range(3))
    table = permutation()
    for period in (256, 8):
        compiled, plain = np.empty(3000), np.empty(3000)
        noise_kernels.noise_points(x, y, z, period, table, compiled)
        interpreted.noise_points(x, y, z, period, table, plain)
        assert np.array_equal(compiled, plain)
    points = rng.uniform(-4.0, 4.0, (500, 3))
    shifts = rng.uniform(0.0, 256.0, (4, 3))
    compiled, plain = np.empty(500), np.empty(500)
    noise_kernels.turbulence_points(points, shifts, table, compiled)
    interpreted.turbulence_points(points, shifts, table, plain)
    assert np.array_equal(compiled, plain)


def test_too_many_interpreted_evaluations_ask_for_numba(
    interpreted, monkeypatch: pytest.MonkeyPatch
) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setitem(sys.modules, "vkvol.cpu.noise_kernels", interpreted)
    monkeypatch.setattr("vkvol.cpu.noise_kernels", interpreted, raising=False)
    monkeypatch.setattr(noise, "_interpreted", noise.INTERPRETED_MAX - 8)
    eight = np.zeros(8)
    assert improved_noise(eight, eight, eight).shape == (8,)  # up to the bound
    with pytest.raises(ModuleNotFoundError, match="need numba") as refused:
        turbulence(np.zeros((1, 3)), (0.0, 0.0, 0.0), 1)  # one past it, over the process
    assert refused.value.name == "numba"
