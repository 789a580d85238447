"""Images in and out for the tests (EXR through OpenEXR, PNG sizes from the IHDR chunk), what a
failed render may leave behind, and the one check that a rendered image is plausible."""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR

OUTPUT_SUFFIXES = (".exr", ".png")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def read_exr(path: Path) -> npt.NDArray[np.float32]:
    """An RGBA EXR as a (height, width, 4) float32 array, channels in R, G, B, A order."""
    with OpenEXR.File(str(path)) as exr:
        channels = exr.channels()
        assert "RGBA" in channels, f"{path}: channels {sorted(channels)}, expected R, G, B, A"
        pixels = np.asarray(channels["RGBA"].pixels)
    assert pixels.dtype == np.float32, f"{path}: {pixels.dtype}, expected 32-bit float"
    assert pixels.ndim == 3 and pixels.shape[2] == 4, f"{path}: shape {pixels.shape}"
    return pixels


def read_exr_header(path: Path) -> dict[str, Any]:
    with OpenEXR.File(str(path)) as exr:
        return dict(exr.header())


def write_exr(path: Path, channels: npt.NDArray[Any] | dict[str, npt.NDArray[Any]]) -> Path:
    """An EXR of RGBA pixels (an array) or of named channels (e.g. {"Z": depth})."""
    path.parent.mkdir(parents=True, exist_ok=True)
    named = channels if isinstance(channels, dict) else {"RGBA": channels}
    named = {name: np.ascontiguousarray(value, dtype=np.float32) for name, value in named.items()}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, named) as exr:
        exr.write(str(path))
    return path


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk, after checking the signature."""
    head = path.read_bytes()[:33]
    assert head[:8] == PNG_SIGNATURE, f"{path}: not a PNG (starts {head[:8]!r})"
    length, chunk = struct.unpack(">I4s", head[8:16])
    assert chunk == b"IHDR" and length == 13, f"{path}: first chunk {chunk!r}, expected IHDR"
    width, height = struct.unpack(">II", head[16:24])
    return width, height


def write_png_header(path: Path, width: int, height: int) -> Path:
    """Enough of a PNG for its size to be read (what the scene schema reads: the IHDR chunk)."""
    ihdr = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([8, 6, 0, 0, 0])
    path.write_bytes(PNG_SIGNATURE + (13).to_bytes(4, "big") + b"IHDR" + ihdr + b"\0" * 4)
    return path


def outputs_in(out_dir: Path) -> list[str]:
    """Files a render may only leave behind when it succeeded."""
    if not out_dir.exists():
        return []
    return sorted(
        p.name
        for p in out_dir.iterdir()
        if p.suffix in OUTPUT_SUFFIXES or p.name == "manifest.json"
    )


def assert_plausible(
    pixels: npt.NDArray[np.float32],
    *,
    shape: tuple[int, int] | None = None,
    background: Sequence[float] | None = None,
    emission_max: float | None = None,
    shows_something: bool = True,
) -> None:
    """The one check that a rendered RGBA image is a plausible picture (docs/job-format.md,
    "Runner output"): finite, alpha = 1 - T in [0, 1] and

    - absorption mode (`background` given): rgb = T x background exactly where T = 1 - alpha;
    - emission-absorption (a premultiplied layer): rgb >= 0, and where the emission per unit
      opacity is at most `emission_max`, rgb <= emission_max x alpha (the integral of
      T sigma c dt is at most max(c) times the integral of T sigma dt);

    and, where the image must show something, neither empty nor uniform."""
    assert pixels.ndim == 3 and pixels.shape[2] == 4, pixels.shape
    if shape is not None:
        assert pixels.shape[:2] == shape, f"image {pixels.shape[:2]}, expected {shape}"
    assert np.all(np.isfinite(pixels)), f"{np.count_nonzero(~np.isfinite(pixels))} NaN or Inf"
    rgb, alpha = pixels[..., :3].astype(np.float64), pixels[..., 3].astype(np.float64)
    assert alpha.min() >= 0.0 and alpha.max() <= 1.0, (alpha.min(), alpha.max())
    if background is not None:
        expected = (1.0 - alpha)[..., None] * np.asarray(background[:3], dtype=np.float64)
        worst = np.abs(rgb - expected).max()
        assert worst <= 1e-5 * max(1.0, float(np.max(background[:3]))), (
            f"absorption: rgb differs from (1 - alpha) x background by {worst:.3g}"
        )
    else:
        assert rgb.min() >= 0.0, f"negative premultiplied rgb {rgb.min()}"
        if emission_max is not None:
            excess = rgb - emission_max * alpha[..., None]
            assert excess.max() <= 1e-5 * max(1.0, emission_max), (
                f"premultiplied rgb exceeds {emission_max} x alpha by {excess.max():.3g}"
            )
    if shows_something:
        assert alpha.max() > 0.1, f"empty: alpha at most {alpha.max()}"
        assert np.ptp(alpha) > 0.05 or np.ptp(rgb) > 0.05, "uniform: no feature in the image"


def exr_of_size(path: Path, width: int, height: int) -> Path:
    """An RGBA EXR of ones, of a given size (what the geometry's image checks read)."""
    return write_exr(path, np.ones((height, width, 4), dtype=np.float32))
