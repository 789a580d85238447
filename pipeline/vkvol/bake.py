"""`vkvol bake`: a scene's assets, precomputed on the host and stored content-addressed.

The talk's "Future Work" for static volumes: precalculate gradients (lighting) and store them in
RGB; a coarse maximum-density grid lets a marcher skip empty space; a tileable noise texture is
the talk's "noise stored in a 3D texture"; a flame without a profile image gets a procedural
teardrop profile (the talk's flame "cross-section" texture). Each asset is a little-endian raw
file, x fastest (the profile: an RGBA float EXR), its name `<kind>-<16 hex of the sha256 of its
inputs and parameters>.<raw|exr>`, written atomically (temporary file, then rename); a file that
already exists is the asset and is not recomputed. `DIR/bake.json` lists the assets: kind, file,
dims, dtype, channels and what each was made from. `vkvol render` bakes a flame's assets the same
way into `DIR/assets/`, so that a second render reuses them.

Array conventions: a volume of dims [x, y, z] is a numpy array of shape (z, y, x), so that its
C-order bytes are x fastest.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import secrets
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR

from .lut import LUT_SIZE, bake_gradient
from .paths import repo_root
from .scene import Explosion, Fireball, Flame, Scene, TextureVolume
from .volume_files import volume_info, world_bounds

__all__ = [
    "BAKE_VERSION",
    "MANIFEST_NAME",
    "MAX_GRID_APRON",
    "MAX_GRID_BLOCK",
    "NOISE_CELLS",
    "NOISE_SIZE",
    "PROFILE_HEIGHT",
    "PROFILE_WIDTH",
    "Asset",
    "BakeError",
    "BakeResult",
    "FlameAssets",
    "asset_digest",
    "asset_file_name",
    "bake_scene",
    "flame_assets",
    "flame_profile",
    "gradients",
    "improved_noise",
    "max_grid",
    "noise_texture",
    "perlin_permutation",
]

# Part of every asset's hash: bump it when an asset's computation changes, so that old files
# are not taken for new ones.
BAKE_VERSION = 1
MANIFEST_NAME = "bake.json"
MAX_GRID_BLOCK = 8  # VKVOL_SKIP_GRID_BLOCK in shaders/include/vkvol_interface.h (a test checks)
MAX_GRID_APRON = 1  # trilinear filtering reads the neighbouring voxel on each side
NOISE_SIZE = 64
NOISE_CELLS = 8
PROFILE_WIDTH = 64
PROFILE_HEIGHT = 128
# Part of the profile's hash: change it with the shape `flame_profile` draws.
PROFILE_SHAPE = "teardrop-1"
PERMUTATION_HEADER = Path("shaders") / "include" / "perlin_permutation.h"

F32 = np.dtype("<f4")
FloatArray = npt.NDArray[np.float64]


class BakeError(Exception):
    """An asset that cannot be baked (a bad parameter, an unreadable volume file)."""


# ---------------------------------------------------------------------------------------------
# Content addressing


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def asset_digest(kind: str, inputs: dict[str, Any]) -> str:
    """The sha256 (hex) of an asset's kind, the bake version and its inputs and parameters."""
    text = _canonical({"kind": kind, "bake_version": BAKE_VERSION, "inputs": inputs})
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def asset_file_name(kind: str, digest: str, ext: str = "raw") -> str:
    return f"{kind}-{digest[:16]}.{ext}"


def _file_sha256(path: Path) -> str:
    with open(path, "rb") as file:
        return hashlib.file_digest(file, "sha256").hexdigest()


@contextlib.contextmanager
def _temporary(out_dir: Path, name: str) -> Iterator[Path]:
    """A path for a temporary file beside `out_dir/name` (not created, so that whoever writes it
    creates it with the usual permissions), renamed to `name` when the block succeeds."""
    temporary = out_dir / f".{name}.{secrets.token_hex(6)}.tmp"
    try:
        yield temporary
        os.replace(temporary, out_dir / name)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


def _write_exr(out_dir: Path, name: str, rgba: npt.NDArray[np.float32]) -> None:
    """An RGBA float EXR (channels R, G, B, A; top row first), written atomically."""
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    pixels = np.ascontiguousarray(rgba, dtype=np.float32)
    with _temporary(out_dir, name) as temporary, OpenEXR.File(header, {"RGBA": pixels}) as exr:
        exr.write(str(temporary))


def _write_bytes(out_dir: Path, name: str, data: bytes | npt.NDArray[Any]) -> None:
    with _temporary(out_dir, name) as temporary, open(temporary, "xb") as file:
        if isinstance(data, bytes):
            file.write(data)
        else:
            np.ascontiguousarray(data, dtype=F32).tofile(file)
        file.flush()
        os.fsync(file.fileno())


# ---------------------------------------------------------------------------------------------
# Perlin's Improved Noise, fp64 reference


def perlin_permutation(root: Path | None = None) -> npt.NDArray[np.int64]:
    """Perlin's permutation table, parsed from the VKVOL_PERLIN_PERMUTATION macro of
    shaders/include/perlin_permutation.h (the one copy the runner uploads to the shaders)."""
    path = (repo_root() if root is None else root) / PERMUTATION_HEADER
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise BakeError(f"cannot read the noise permutation {path}: {error}") from None
    match = re.search(r"^[ \t]*#[ \t]*define[ \t]+VKVOL_PERLIN_PERMUTATION\b(.*)$", text, re.M)
    if match is None:
        raise BakeError(f"{path}: no #define VKVOL_PERLIN_PERMUTATION")
    # The macro's body: its line and the continuation lines after it (each ending in "\\").
    lines = [match.group(1)]
    for line in text[match.end() :].splitlines()[1:]:
        if not lines[-1].rstrip().endswith("\\"):
            break
        lines.append(line)
    values = [int(v) for v in re.findall(r"\b\d+\b", " ".join(lines))]
    if sorted(values) != list(range(256)):
        raise BakeError(
            f"{path}: VKVOL_PERLIN_PERMUTATION is not a permutation of 0..255 "
            f"({len(values)} numbers)"
        )
    return np.array(values, dtype=np.int64)


def _fade(t: FloatArray) -> FloatArray:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _lerp(t: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    return a + t * (b - a)


def _grad(hash_: npt.NDArray[np.int64], x: FloatArray, y: FloatArray, z: FloatArray) -> FloatArray:
    h = hash_ & 15
    u = np.where(h < 8, x, y)
    v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
    return np.where(h & 1 == 0, u, -u) + np.where(h & 2 == 0, v, -v)


def improved_noise(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    z: npt.ArrayLike,
    period: int = 256,
    permutation: npt.NDArray[np.int64] | None = None,
) -> FloatArray:
    """Perlin's Improved Noise (SIGGRAPH 2002 reference) in fp64, vectorised over arrays.

    With `period` P (a divisor of 256) the lattice wraps every P cells, so that
    noise(x + P, y, z) = noise(x, y, z); P = 256 is the reference noise itself.
    """
    if period < 1 or 256 % period:
        raise BakeError(f"a noise period must divide 256, got {period}")
    perm = perlin_permutation() if permutation is None else permutation
    xs, ys, zs = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    cells = [np.floor(c) for c in (xs, ys, zs)]
    x0, y0, z0 = (c.astype(np.int64) % period for c in cells)
    x1, y1, z1 = ((c + 1) % period for c in (x0, y0, z0))
    fx, fy, fz = (c - f for c, f in zip((xs, ys, zs), cells, strict=True))
    u, v, w = _fade(fx), _fade(fy), _fade(fz)

    def hashed(i: Any, j: Any, k: Any) -> npt.NDArray[np.int64]:
        # p[p[p[X] + Y] + Z] of the reference, its doubled table being indices mod 256.
        return perm[(perm[(perm[i] + j) & 255] + k) & 255]

    return _lerp(
        w,
        _lerp(
            v,
            _lerp(
                u, _grad(hashed(x0, y0, z0), fx, fy, fz), _grad(hashed(x1, y0, z0), fx - 1, fy, fz)
            ),
            _lerp(
                u,
                _grad(hashed(x0, y1, z0), fx, fy - 1, fz),
                _grad(hashed(x1, y1, z0), fx - 1, fy - 1, fz),
            ),
        ),
        _lerp(
            v,
            _lerp(
                u,
                _grad(hashed(x0, y0, z1), fx, fy, fz - 1),
                _grad(hashed(x1, y0, z1), fx - 1, fy, fz - 1),
            ),
            _lerp(
                u,
                _grad(hashed(x0, y1, z1), fx, fy - 1, fz - 1),
                _grad(hashed(x1, y1, z1), fx - 1, fy - 1, fz - 1),
            ),
        ),
    )


def noise_coordinates(size: int = NOISE_SIZE, cells: int = NOISE_CELLS) -> FloatArray:
    """The lattice coordinates of the voxel centres along one axis: (i + 0.5) * cells / size."""
    return (np.arange(size, dtype=np.float64) + 0.5) * (cells / size)


def check_noise_parameters(size: int, cells: int) -> None:
    if size < 1:
        raise BakeError(f"the noise texture needs at least 1 voxel, got {size}")
    if cells < 1 or 256 % cells or cells > size:
        raise BakeError(
            f"noise cells must be a divisor of 256 (1, 2, 4, ... 256) and at most the texture "
            f"size {size}, got {cells}"
        )


def noise_texture(
    size: int = NOISE_SIZE,
    cells: int = NOISE_CELLS,
    permutation: npt.NDArray[np.int64] | None = None,
) -> npt.NDArray[np.float32]:
    """A tileable size^3 texture of Improved Noise, shape (z, y, x): voxel (i, j, k) holds the
    noise of period `cells` at `noise_coordinates`, so voxel i + size would repeat voxel i."""
    check_noise_parameters(size, cells)
    c = noise_coordinates(size, cells)
    zz, yy, xx = np.meshgrid(c, c, c, indexing="ij")
    return improved_noise(xx, yy, zz, cells, permutation).astype(np.float32)


# ---------------------------------------------------------------------------------------------
# The flame's profile


def _sd_teardrop(
    x: FloatArray, y: FloatArray, radius: float, tip_radius: float, length: float
) -> FloatArray:
    """The signed distance to a 2D teardrop (an uneven capsule, Quilez): a disc of `radius` at
    the origin joined by tangent lines to a disc of `tip_radius` at (0, length)."""
    x = np.abs(x)
    b = (radius - tip_radius) / length
    a = math.sqrt(1.0 - b * b)
    k = -b * x + a * y
    return np.where(
        k < 0.0,
        np.hypot(x, y) - radius,
        np.where(k > a * length, np.hypot(x, y - length) - tip_radius, a * x + b * y - radius),
    )


def _ramp_at(stops: Sequence[Sequence[float]], u: FloatArray) -> FloatArray:
    """The piecewise-linear ramp of `[pos, r, g, b, a]` stops at u, clamped at the ends."""
    table = np.asarray(stops, dtype=np.float64)
    return np.stack([np.interp(u, table[:, 0], table[:, c]) for c in range(1, 5)], axis=-1)


def flame_profile(
    stops: Sequence[Sequence[float]],
    width: int = PROFILE_WIDTH,
    height: int = PROFILE_HEIGHT,
    aspect: float = 2.0,
) -> npt.NDArray[np.float32]:
    """A candle flame's cross-section, shape (height, width, 4), linear RGBA, top row first, as
    shaders/volumes/flame.glsl reads it: column i is the distance (i + 0.5) / width from the axis
    in units of the box's half width, row j the height 1 - (j + 0.5) / height as a fraction of
    the box's height (the top row is the top of the flame).

    The shape is a teardrop, round in world space for a box `aspect` times as tall as it is wide:
    widest in the bottom third, narrowing to a tip near the top, clear of every edge of the
    image (the look-up clamps there). Inside, the depth below its outline is the temperature,
    hottest in the round part; `stops` map 1 - temperature to colour and opacity, so that the
    ramp's start is the core and its end the flame's edge. Outside the shape, RGBA is 0.
    """
    if width < 2 or height < 2:
        raise BakeError(f"a profile needs at least 2x2 texels, got {width}x{height}")
    if not (math.isfinite(aspect) and aspect > 0.0):
        raise BakeError(f"the box's aspect must be a positive number, got {aspect}")
    # Texel centres in units of the box's half width: x from the axis, y up from the bottom.
    x = (np.arange(width, dtype=np.float64) + 0.5) / width
    h = 1.0 - (np.arange(height, dtype=np.float64) + 0.5) / height
    y = h * 2.0 * aspect
    yy, xx = np.meshgrid(y, x, indexing="ij")
    # The round part's centre a quarter of the way up, its bottom at least a tenth above the
    # floor; the tip at 92 % of the height.
    scale = 2.0 * aspect  # box heights to half widths
    centre, tip = 0.27 * scale, 0.92 * scale
    radius = min(0.6, (0.27 - 0.1) * scale)
    tip_radius = 0.02 * min(1.0, scale)
    distance = _sd_teardrop(xx, yy - centre, radius, tip_radius, tip - centre)
    temperature = np.clip(-distance / radius, 0.0, 1.0)
    rgba = _ramp_at(stops, 1.0 - temperature)
    # A candle flame's base is dim and thin, where the air comes in: fade colour and opacity in
    # towards the round part's centre, so that the turbulence frays the tip, not the base.
    t = np.clip((yy - (centre - radius)) / (1.4 * radius), 0.0, 1.0)
    rgba *= ((t * t * (3.0 - 2.0 * t)) ** 2)[..., None]
    rgba[distance >= 0.0] = 0.0
    return rgba.astype(np.float32)


# ---------------------------------------------------------------------------------------------
# Volume-derived assets


def _difference(values: FloatArray, axis: int) -> FloatArray:
    """d(values)/d(index) along `axis`: central differences, one-sided on the two faces."""
    v = np.moveaxis(values, axis, 0)
    out = np.zeros_like(v)
    if v.shape[0] >= 2:
        out[1:-1] = (v[2:] - v[:-2]) * 0.5
        out[0] = v[1] - v[0]
        out[-1] = v[-1] - v[-2]
    return np.moveaxis(out, 0, axis)


def gradients(values: npt.ArrayLike, voxel_size: Sequence[float]) -> npt.NDArray[np.float32]:
    """The gradient of a (z, y, x) volume in world units, shape (z, y, x, 3), channels
    (d/dx, d/dy, d/dz): central differences in voxel units (one-sided at the faces), divided
    by the voxel size (sx, sy, sz) of each axis. Computed in fp64, stored as f32."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 3:
        raise ValueError(f"a volume is a 3D array, got shape {v.shape}")
    sx, sy, sz = (float(s) for s in voxel_size)
    channels = [_difference(v, 2) / sx, _difference(v, 1) / sy, _difference(v, 0) / sz]
    return np.stack(channels, axis=-1).astype(np.float32)


def max_grid_dims(dims: Sequence[int], block: int = MAX_GRID_BLOCK) -> list[int]:
    """[x, y, z] cells of the max grid: ceil(n / block) per axis."""
    return [-(-n // block) for n in dims]


def max_grid(
    values: npt.ArrayLike, block: int = MAX_GRID_BLOCK, apron: int = MAX_GRID_APRON
) -> npt.NDArray[np.float32]:
    """The maximum of a (z, y, x) volume over each block^3 block (partial blocks at the far
    edges), each block widened by `apron` voxels on every side (clamped to the volume), since a
    trilinear sample inside a block reads its neighbours: cell b along an axis covers the voxels
    [b * block - apron, (b + 1) * block - 1 + apron]. Shape (ceil(z/block), ...)."""
    v = np.asarray(values, dtype=np.float32)
    if v.ndim != 3:
        raise ValueError(f"a volume is a 3D array, got shape {v.shape}")
    if block < 1 or apron < 0:
        raise ValueError(f"block must be >= 1 and apron >= 0, got {block}, {apron}")
    # The apron first: a running maximum over 2 * apron + 1 voxels along each axis (separable).
    for axis in range(3):
        moved = np.moveaxis(v, axis, 0)
        widened = moved.copy()
        for shift in range(1, min(apron, moved.shape[0] - 1) + 1):
            np.maximum(widened[shift:], moved[:-shift], out=widened[shift:])
            np.maximum(widened[:-shift], moved[shift:], out=widened[:-shift])
        v = np.moveaxis(widened, 0, axis)
    # Then the blocks: pad to whole blocks with -inf and reduce.
    pad = [(0, -n % block) for n in v.shape]
    padded = np.pad(v, pad, constant_values=-np.inf)
    gz, gy, gx = (n // block for n in padded.shape)
    return padded.reshape(gz, block, gy, block, gx, block).max(axis=(1, 3, 5))


# ---------------------------------------------------------------------------------------------
# Baking a scene


@dataclass
class Asset:
    kind: str
    file: str
    digest: str
    cached: bool
    entry: dict[str, Any]


@dataclass
class BakeResult:
    out_dir: Path
    manifest_path: Path
    manifest: dict[str, Any]
    assets: list[Asset] = field(default_factory=list)
    manifest_written: bool = True


Report = Callable[[Asset], None]


class _Baker:
    def __init__(self, out_dir: Path, report: Report | None) -> None:
        self.out_dir = out_dir
        self.report = report
        self.assets: list[Asset] = []

    def record(
        self, kind: str, digest: str, cached: bool, entry: dict[str, Any], ext: str = "raw"
    ) -> Asset:
        name = asset_file_name(kind, digest, ext)
        full = {"kind": kind, "file": name, **entry, "inputs_sha256": digest}
        asset = Asset(kind, name, digest, cached, full)
        self.assets.append(asset)
        if self.report is not None:
            self.report(asset)
        return asset

    def is_made(self, name: str, expected_bytes: int | None) -> bool:
        """Whether the asset's file exists (with the right size, which an atomic write always
        leaves; a file of another size is made again; None: any size, for compressed files)."""
        path = self.out_dir / name
        return path.is_file() and (expected_bytes is None or path.stat().st_size == expected_bytes)

    def add(
        self,
        kind: str,
        inputs: dict[str, Any],
        entry: dict[str, Any],
        make: Callable[[Path, str], None],
        expected_bytes: int | None,
        ext: str = "raw",
    ) -> Asset:
        """The asset of `kind` made from `inputs`: `make(out_dir, name)` writes it unless its
        file exists already. The same asset asked for twice is listed once."""
        digest = asset_digest(kind, inputs)
        for asset in self.assets:
            if asset.kind == kind and asset.digest == digest:
                return asset
        name = asset_file_name(kind, digest, ext)
        cached = self.is_made(name, expected_bytes)
        if not cached:
            make(self.out_dir, name)
        return self.record(kind, digest, cached, entry, ext)


def _ramp(baker: _Baker, key: str, stops: list[list[float]]) -> None:
    inputs = {"stops": stops, "size": LUT_SIZE}
    entry = {
        "dims": [LUT_SIZE],
        "dtype": "f32",
        "channels": 4,
        "layout": f"RGBA per entry, linear; entry k is the ramp at u = (k + 0.5) / {LUT_SIZE}, "
        "interpolated linearly between the stops and clamped at the ends",
        "from": {"key": key, "stops": stops},
    }

    def make(out_dir: Path, name: str) -> None:
        _write_bytes(out_dir, name, bake_gradient(stops).astype(np.float32))

    baker.add("ramp", inputs, entry, make, LUT_SIZE * 4 * 4)


def _texture_assets(baker: _Baker, volume: TextureVolume, runner: Path | None) -> None:
    source_sha = _file_sha256(volume.file)
    inputs: dict[str, Any] = {"file_sha256": source_sha, "format": volume.file.suffix.lower()}
    if volume.dims is not None:
        inputs.update(dims=list(volume.dims), type=volume.type)
    volume_digest = asset_digest("volume", inputs)
    volume_name = asset_file_name("volume", volume_digest)
    raw_args = {"dims": volume.dims, "voxel_type": volume.type, "runner": runner}
    # The runner reads the file either way, since the dimensions and world bounds go into the
    # entries; it converts the voxels only when the converted file is not there yet.
    info = None
    if (baker.out_dir / volume_name).is_file():
        info = volume_info(volume.file, **raw_args)
        cached = baker.is_made(volume_name, int(np.prod(info["dims"])) * 4)
    else:
        cached = False
    if not cached:
        with _temporary(baker.out_dir, volume_name) as temporary:
            info = volume_info(volume.file, f32_out=temporary, **raw_args)
            expected = int(np.prod(info["dims"])) * 4
            size = temporary.stat().st_size
            if size != expected:
                raise BakeError(
                    f"volume.file {volume.file}: the runner wrote {size} bytes of f32, "
                    f"expected {expected} for dims {info['dims']}"
                )
    assert info is not None
    dims = [int(n) for n in info["dims"]]
    voxel_count = int(np.prod(dims))
    bounds = (
        [list(corner) for corner in volume.bounds]
        if volume.bounds is not None
        else world_bounds(info)
    )
    if bounds is None:  # pragma: no cover - the schema asks .raw and TIFF files for bounds
        raise BakeError(f"volume.file {volume.file}: no world bounds; set volume.bounds")
    voxel_size = [(hi - lo) / n for lo, hi, n in zip(bounds[0], bounds[1], dims, strict=True)]

    source: dict[str, Any] = {
        "key": "volume.file",
        "file": str(volume.file),
        "sha256": source_sha,
        "description": info.get("description"),
    }
    if volume.dims is not None:
        source.update(dims=list(volume.dims), type=volume.type)
    volume_entry = {
        "dims": dims,
        "dtype": "f32",
        "channels": 1,
        "layout": "x fastest; u8 and u16 voxels scaled to [0, 1]",
        "bounds": bounds,
        "voxel_size": voxel_size,
        "from": source,
    }

    baker.record("volume", volume_digest, cached, volume_entry)
    # Cached or not, the voxels are read only if a derived asset needs computing.
    values_cache: list[npt.NDArray[np.float32]] = []

    def values() -> npt.NDArray[np.float32]:
        if not values_cache:
            data = np.fromfile(baker.out_dir / volume_name, dtype=F32)
            values_cache.append(data.reshape(dims[2], dims[1], dims[0]))
        return values_cache[0]

    derived = {"volume": volume_name, "volume_inputs_sha256": volume_digest}
    gradient_inputs = {**derived, "dims": dims, "bounds": bounds}
    gradient_entry = {
        "dims": dims,
        "dtype": "f32",
        "channels": 3,
        "layout": "x fastest, 3 floats per voxel: (d/dx, d/dy, d/dz) of the voxel value per "
        "world unit (times volume.density for the extinction's gradient)",
        "from": {
            **derived,
            "method": "central differences in voxel units, one-sided at the faces, divided by "
            "the voxel size of each axis",
            "bounds": bounds,
            "voxel_size": voxel_size,
        },
    }
    baker.add(
        "gradient",
        gradient_inputs,
        gradient_entry,
        lambda out, name: _write_bytes(out, name, gradients(values(), voxel_size)),
        voxel_count * 12,
    )

    block, apron = MAX_GRID_BLOCK, MAX_GRID_APRON
    grid_dims = max_grid_dims(dims, block)
    grid_entry = {
        "dims": grid_dims,
        "dtype": "f32",
        "channels": 1,
        "layout": f"x fastest; cell (i, j, k) is the maximum voxel value over the voxels "
        f"[{block}i - {apron}, {block}i + {block - 1 + apron}] (and likewise in y and z), "
        "clamped to the volume",
        "from": {**derived, "volume_dims": dims, "block": block, "apron": apron},
    }
    baker.add(
        "maxgrid",
        {**derived, "dims": dims, "block": block, "apron": apron},
        grid_entry,
        lambda out, name: _write_bytes(out, name, max_grid(values(), block, apron)),
        int(np.prod(grid_dims)) * 4,
    )


def _profile_aspect(bounds: Sequence[Sequence[float]]) -> float:
    """The box's height over its width (x), rounded so that the asset's hash is stable."""
    (x0, y0, _), (x1, y1, _) = bounds
    return round((y1 - y0) / (x1 - x0), 9)


def _profile(baker: _Baker, volume: Flame) -> Asset:
    stops = volume.ramp
    aspect = _profile_aspect(volume.bounds)
    width, height = PROFILE_WIDTH, PROFILE_HEIGHT
    inputs = {
        "stops": stops,
        "width": width,
        "height": height,
        "aspect": aspect,
        "shape": PROFILE_SHAPE,
    }
    entry = {
        "dims": [width, height],
        "dtype": "f32",
        "channels": 4,
        "layout": "an RGBA float EXR, top row first: x is the distance from the flame's axis "
        "(left edge on the axis, right edge the box's side), the top row the top of the flame; "
        "linear colour, alpha the opacity",
        "from": {
            "key": "volume.gradient" if volume.gradient is not None else "default flame gradient",
            "stops": stops,
            "shape": "teardrop (uneven capsule) distance field, round for the box's aspect",
            "aspect": aspect,
        },
    }
    return baker.add(
        "profile",
        inputs,
        entry,
        lambda out, name: _write_exr(out, name, flame_profile(stops, width, height, aspect)),
        None,
        ext="exr",
    )


def _noise(baker: _Baker, size: int, cells: int, root: Path | None) -> Asset:
    check_noise_parameters(size, cells)
    permutation = perlin_permutation(root)
    inputs = {"size": size, "cells": cells, "permutation": permutation.tolist()}
    entry = {
        "dims": [size, size, size],
        "dtype": "f32",
        "channels": 1,
        "layout": f"x fastest; voxel (i, j, k) is noise((i + 0.5) * {cells} / {size}, ...) with "
        f"the lattice wrapped every {cells} cells, so the texture tiles",
        "from": {
            "function": "Perlin's Improved Noise (2002), fp64 reference",
            "permutation": str(PERMUTATION_HEADER),
            "cells": cells,
            "period_voxels": size,
        },
    }
    return baker.add(
        "noise",
        inputs,
        entry,
        lambda out, name: _write_bytes(out, name, noise_texture(size, cells, permutation)),
        size**3 * 4,
    )


def bake_scene(
    scene: Scene,
    out_dir: Path,
    *,
    scene_path: Path | None = None,
    overrides: Sequence[str] = (),
    noise: bool = False,
    noise_cells: int = NOISE_CELLS,
    noise_size: int = NOISE_SIZE,
    runner: Path | None = None,
    root: Path | None = None,
    report: Report | None = None,
) -> BakeResult:
    """Bake the scene's assets into `out_dir` and write `out_dir/bake.json` (only when its
    content changes, so that a second bake of the same scene touches no file).

    Raises BakeError, VolumeFileError (the runner cannot read the volume file),
    RunnerNotFoundError and OSError.
    """
    if noise:
        check_noise_parameters(noise_size, noise_cells)
    out_dir.mkdir(parents=True, exist_ok=True)
    baker = _Baker(out_dir, report)
    volume = scene.volume
    if isinstance(volume, Fireball | Explosion):
        _ramp(baker, "volume.gradient", volume.gradient)
    elif isinstance(volume, Flame):
        if volume.profile is None:
            _profile(baker, volume)
        _noise(baker, NOISE_SIZE, volume.noise_cells, root)
    elif isinstance(volume, TextureVolume):
        if volume.ramp is not None:
            _ramp(baker, "volume.ramp", volume.ramp)
        _texture_assets(baker, volume, runner)
    if noise:
        _noise(baker, noise_size, noise_cells, root)
    manifest: dict[str, Any] = {
        "version": BAKE_VERSION,
        "scene": str(scene_path.resolve()) if scene_path is not None else None,
        "overrides": list(overrides),
        "volume_kind": volume.kind,
        "assets": [asset.entry for asset in baker.assets],
    }
    text = (json.dumps(manifest, indent=2, allow_nan=False) + "\n").encode("utf-8")
    manifest_path = out_dir / MANIFEST_NAME
    try:
        unchanged = manifest_path.read_bytes() == text
    except OSError:
        unchanged = False
    if not unchanged:
        _write_bytes(out_dir, MANIFEST_NAME, text)
    return BakeResult(out_dir, manifest_path, manifest, baker.assets, not unchanged)


@dataclass
class FlameAssets:
    profile: Path  # the profile image: the scene's own or the baked teardrop
    noise: Path  # the tileable noise texture, NOISE_SIZE^3 f32
    result: BakeResult


def flame_assets(scene: Scene, assets_dir: Path, *, root: Path | None = None) -> FlameAssets:
    """Bake a flame scene's profile (unless it names its own) and noise texture into
    `assets_dir`, as `vkvol bake` would: an asset already there is reused, not recomputed."""
    volume = scene.volume
    if not isinstance(volume, Flame):
        raise BakeError(f"only a flame has flame assets, not a {volume.kind} volume")
    result = bake_scene(scene, assets_dir, root=root)
    files = {asset.kind: assets_dir.absolute() / asset.file for asset in result.assets}
    profile = volume.profile if volume.profile is not None else files["profile"]
    return FlameAssets(profile=profile, noise=files["noise"], result=result)
