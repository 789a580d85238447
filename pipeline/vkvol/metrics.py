"""Image error metrics, for linear HDR images and for their sRGB LDR previews: RMSE,
max abs, PSNR, relative MSE, NVIDIA FLIP (flip-evaluator), NaN and Inf counts, and error
heatmap PNGs."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import flip_evaluator
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[Any]


@dataclass
class Errors:
    rmse: float
    max_abs: float
    psnr_db: float  # against the reference's peak (1 for LDR); inf when identical
    rel_mse: float  # mean of (test - ref)^2 / (ref^2 + 1e-2), as in the rendering literature
    flip: float  # mean FLIP
    nan: int  # pixels with a NaN in the test image
    inf: int  # pixels with an Inf in the test image

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def linear_to_srgb(linear: Array) -> Array:
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def _rgb(image: Array) -> npt.NDArray[np.float32]:
    image = np.asarray(image, dtype=np.float32)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 3 or 4) image, got shape {image.shape}")
    return np.ascontiguousarray(image[..., :3])


def compare(reference: Array, test: Array, kind: Literal["hdr", "ldr"] = "hdr") -> Errors:
    """Errors of `test` against `reference` on rgb. "hdr" compares the linear values; "ldr" the
    8-bit sRGB encodings (clamped to [0, 1]) a preview shows."""
    ref, out = _rgb(reference), _rgb(test)
    if ref.shape != out.shape:
        raise ValueError(f"image sizes differ: {ref.shape} and {out.shape}")
    nan = int(np.isnan(out).any(axis=-1).sum())
    inf = int(np.isinf(out).any(axis=-1).sum())
    finite = np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
    if kind == "ldr":
        ref = np.round(linear_to_srgb(ref) * 255) / 255
        finite = np.round(linear_to_srgb(finite) * 255) / 255
    difference = finite.astype(np.float64) - ref
    mse = float(np.mean(difference**2))
    peak = 1.0 if kind == "ldr" else max(float(np.max(ref)), 1e-12)
    psnr = math.inf if mse == 0 else 10 * math.log10(peak**2 / mse)
    rel_mse = float(np.mean(difference**2 / (ref.astype(np.float64) ** 2 + 1e-2)))
    _, mean_flip = _flip(ref, finite, kind)
    return Errors(
        rmse=math.sqrt(mse),
        max_abs=float(np.max(np.abs(difference))),
        psnr_db=psnr,
        rel_mse=rel_mse,
        flip=float(mean_flip),
        nan=nan,
        inf=inf,
    )


def _flip(
    reference: npt.NDArray[np.float32], test: npt.NDArray[np.float32], kind: str
) -> tuple[npt.NDArray[np.float32], float]:
    """The per-pixel FLIP map (H, W) and its mean, of finite rgb images."""
    flip_kind = "LDR" if kind == "ldr" else "HDR"
    if flip_kind == "HDR" and float(np.max(reference)) <= 0.0:
        # HDR-FLIP picks its exposures from the reference's luminance range, and a black
        # reference has none (flip-evaluator 1.7 does not return): compare it as LDR.
        flip_kind = "LDR"
        test = np.clip(test, 0.0, 1.0)
    flip_ref = np.ascontiguousarray(reference, dtype=np.float32)
    flip_test = np.ascontiguousarray(test, dtype=np.float32)
    error_map, mean_flip, _ = flip_evaluator.evaluate(
        flip_ref, flip_test, flip_kind, applyMagma=False
    )
    return np.asarray(error_map, dtype=np.float32).reshape(flip_ref.shape[:2]), float(mean_flip)


def flip_map(reference: Array, test: Array) -> npt.NDArray[np.float32]:
    """HDR-FLIP's per-pixel error (H, W) of linear rgb images, NaN and Inf pixels taken as 0
    (count them apart: `compare` does)."""
    ref, out = _rgb(reference), _rgb(test)
    if ref.shape != out.shape:
        raise ValueError(f"image sizes differ: {ref.shape} and {out.shape}")
    finite = np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
    return _flip(ref, finite, "hdr")[0]


def write_heatmap(reference: Array, test: Array, path: Path, scale: float | None = None) -> float:
    """A PNG of the per-pixel max-abs rgb error, black (0) through red and yellow to white
    (`scale`, default the largest error); NaN and Inf pixels are magenta. Returns the scale."""
    ref, out = _rgb(reference), _rgb(test)
    bad = ~np.isfinite(out).all(axis=-1)
    error = np.abs(np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0) - ref).max(axis=-1)
    top = float(error.max()) if scale is None else scale
    write_error_png(error, path, top, bad)
    return top


def write_error_png(error: Array, path: Path, scale: float, bad: Array | None = None) -> Path:
    """A PNG of a per-pixel error (H, W): black (0) through red and yellow to white (`scale`);
    the `bad` pixels (NaN or Inf in the image compared) magenta."""
    x = np.clip(error / scale, 0.0, 1.0) if scale > 0 else np.zeros_like(error)
    rgb = np.stack([np.clip(3 * x, 0, 1), np.clip(3 * x - 1, 0, 1), np.clip(3 * x - 2, 0, 1)], -1)
    if bad is not None:
        rgb[bad] = (1.0, 0.0, 1.0)
    return _save_png(rgb, path)


def write_preview_png(image: Array, path: Path) -> Path:
    """A PNG of a linear rgb image as its sRGB preview (clamped to [0, 1]; NaN and Inf black)."""
    return _save_png(
        linear_to_srgb(np.nan_to_num(_rgb(image), nan=0.0, posinf=0.0, neginf=0.0)), path
    )


def _save_png(rgb: Array, path: Path) -> Path:
    """An (H, W, 3) image of values in [0, 1] as an 8-bit PNG, written to a temporary name and
    renamed."""
    from PIL import Image  # imported where a PNG is written: the bundle leaves Pillow out

    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp.png")
    Image.fromarray((rgb * 255 + 0.5).astype(np.uint8), "RGB").save(temporary)
    temporary.replace(path)
    return path
