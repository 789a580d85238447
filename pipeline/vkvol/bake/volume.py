"""A texture volume's assets: its voxels as raw f32 (converted by the runner, so that every
format reads the same), their gradients and their max grid, and the ramp of any gradient."""

from __future__ import annotations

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


def bake_texture(baker: Baker, volume: TextureVolume, runner: Path | None) -> None:
    source_sha = file_sha256(volume.file)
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
        with atomic_path(baker.out_dir / volume_name) as temporary:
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
        lambda path: write_array(path, gradients(values(), voxel_size)),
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
        lambda path: write_array(path, max_grid(values(), block, apron)),
        int(np.prod(grid_dims)) * 4,
    )
