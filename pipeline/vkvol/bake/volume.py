"""A texture volume's assets: its voxels as raw f32 (converted by the runner, so that every
format reads the same), their gradients and their max grid, and the ramp of any gradient."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..files import atomic_path, write_array
from ..lut import LUT_SIZE, bake_gradient
from ..runner.volume_files import volume_info, world_bounds
from ..scene import TextureVolume
from .grids import MAX_GRID_APRON, MAX_GRID_BLOCK, gradients, max_grid, max_grid_dims
from .store import BakeError, Baker, asset_digest, asset_file_name, file_sha256

__all__ = ["bake_ramp", "bake_texture"]

F32 = np.dtype("<f4")


def bake_ramp(baker: Baker, key: str, stops: list[list[float]]) -> None:
    inputs = {"stops": stops, "size": LUT_SIZE}
    entry = {
        "dims": [LUT_SIZE],
        "dtype": "f32",
        "channels": 4,
        "layout": f"RGBA per entry, linear; entry k is the ramp at u = (k + 0.5) / {LUT_SIZE}, "
        "interpolated linearly between the stops and clamped at the ends",
        "from": {"key": key, "stops": stops},
    }

    def make(path: Path) -> None:
        write_array(path, bake_gradient(stops))

    baker.add("ramp", inputs, entry, make, LUT_SIZE * 4 * 4)


@dataclass
class _Voxels:
    """A texture volume's voxels converted to raw f32 in the bake folder, read once if needed."""

    path: Path
    name: str
    digest: str
    dims: list[int]
    bounds: list[list[float]]
    _values: npt.NDArray[np.float32] | None = None

    @property
    def voxel_size(self) -> list[float]:
        lo, hi = self.bounds
        return [(b - a) / n for a, b, n in zip(lo, hi, self.dims, strict=True)]

    def values(self) -> npt.NDArray[np.float32]:
        if self._values is None:
            data = np.fromfile(self.path, dtype=F32)
            self._values = data.reshape(self.dims[2], self.dims[1], self.dims[0])
        return self._values

    @property
    def derived(self) -> dict[str, Any]:
        """What an asset made from the voxels names them by."""
        return {"volume": self.name, "volume_inputs_sha256": self.digest}


def _convert(baker: Baker, volume: TextureVolume, runner: Path | None) -> tuple[_Voxels, bool]:
    """The volume asset: the file's voxels as raw f32 (the runner reads the file either way,
    since its dimensions and world bounds go into the entries; it converts the voxels only when
    the converted file is not there yet). Returns it and whether it was there."""
    source_sha = file_sha256(volume.file)
    inputs: dict[str, Any] = {"file_sha256": source_sha, "format": volume.file.suffix.lower()}
    if volume.dims is not None:
        inputs.update(dims=list(volume.dims), type=volume.type)
    digest = asset_digest("volume", inputs)
    name = asset_file_name("volume", digest)
    raw_args = {"dims": volume.dims, "voxel_type": volume.type, "runner": runner}
    cached = False
    if (baker.out_dir / name).is_file():
        info = volume_info(volume.file, **raw_args)
        cached = baker.is_made(name, int(np.prod(info["dims"])) * 4)
    if not cached:
        with atomic_path(baker.out_dir / name) as temporary:
            info = volume_info(volume.file, f32_out=temporary, **raw_args)
            expected = int(np.prod(info["dims"])) * 4
            size = temporary.stat().st_size
            if size != expected:
                raise BakeError(
                    f"volume.file {volume.file}: the runner wrote {size} bytes of f32, "
                    f"expected {expected} for dims {info['dims']}"
                )
    bounds = (
        [list(corner) for corner in volume.bounds]
        if volume.bounds is not None
        else world_bounds(info)
    )
    if bounds is None:  # pragma: no cover - the schema asks .raw and TIFF files for bounds
        raise BakeError(f"volume.file {volume.file}: no world bounds; set volume.bounds")
    voxels = _Voxels(baker.out_dir / name, name, digest, [int(n) for n in info["dims"]], bounds)
    source: dict[str, Any] = {
        "key": "volume.file",
        "file": str(volume.file),
        "sha256": source_sha,
        "description": info.get("description"),
    }
    if volume.dims is not None:
        source.update(dims=list(volume.dims), type=volume.type)
    entry = {
        "dims": voxels.dims,
        "dtype": "f32",
        "channels": 1,
        "layout": "x fastest; u8 and u16 voxels scaled to [0, 1]",
        "bounds": bounds,
        "voxel_size": voxels.voxel_size,
        "from": source,
    }
    baker.record("volume", digest, cached, entry)
    return voxels, cached


def _gradients(baker: Baker, voxels: _Voxels) -> None:
    entry = {
        "dims": voxels.dims,
        "dtype": "f32",
        "channels": 3,
        "layout": "x fastest, 3 floats per voxel: (d/dx, d/dy, d/dz) of the voxel value per "
        "world unit (times volume.density for the extinction's gradient)",
        "from": {
            **voxels.derived,
            "method": "central differences in voxel units, one-sided at the faces, divided by "
            "the voxel size of each axis",
            "bounds": voxels.bounds,
            "voxel_size": voxels.voxel_size,
        },
    }
    baker.add(
        "gradient",
        {**voxels.derived, "dims": voxels.dims, "bounds": voxels.bounds},
        entry,
        lambda path: write_array(path, gradients(voxels.values(), voxels.voxel_size)),
        int(np.prod(voxels.dims)) * 12,
    )


def _max_grid(baker: Baker, voxels: _Voxels) -> None:
    block, apron = MAX_GRID_BLOCK, MAX_GRID_APRON
    grid_dims = max_grid_dims(voxels.dims, block)
    entry = {
        "dims": grid_dims,
        "dtype": "f32",
        "channels": 1,
        "layout": f"x fastest; cell (i, j, k) is the maximum voxel value over the voxels "
        f"[{block}i - {apron}, {block}i + {block - 1 + apron}] (and likewise in y and z), "
        "clamped to the volume",
        "from": {**voxels.derived, "volume_dims": voxels.dims, "block": block, "apron": apron},
    }
    baker.add(
        "maxgrid",
        {**voxels.derived, "dims": voxels.dims, "block": block, "apron": apron},
        entry,
        lambda path: write_array(path, max_grid(voxels.values(), block, apron)),
        int(np.prod(grid_dims)) * 4,
    )


def bake_texture(baker: Baker, volume: TextureVolume, runner: Path | None) -> None:
    """A texture volume's assets: its voxels as f32, their gradients and their max grid; the
    voxels are read only if a derived asset needs computing."""
    voxels, _ = _convert(baker, volume, runner)
    _gradients(baker, voxels)
    _max_grid(baker, voxels)
