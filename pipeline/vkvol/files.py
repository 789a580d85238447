"""Writing outputs atomically, and RGBA EXR images in and out, for every module that writes."""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR

__all__ = ["atomic_path", "read_rgba", "write_json", "write_rgba", "write_text"]


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside `path` (same suffix, so that writers that go by the extension
    pick the right format), renamed onto `path` when the block succeeds and removed when it
    fails; folders are made. A reader never sees a half-written file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.stem}.{secrets.token_hex(6)}.tmp{path.suffix}")
    try:
        yield temporary
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


def write_text(path: Path, text: str) -> Path:
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return path


def write_json(path: Path, value: Any) -> Path:
    return write_text(path, json.dumps(value, indent=2, allow_nan=False) + "\n")


def write_rgba(path: Path, rgba: npt.NDArray[Any]) -> Path:
    """A (H, W, 4) image as a 32-bit float RGBA EXR, ZIP-compressed."""
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    pixels = np.ascontiguousarray(rgba, dtype=np.float32)
    with atomic_path(path) as temporary, OpenEXR.File(header, {"RGBA": pixels}) as exr:
        exr.write(str(temporary))
    return path


def read_rgba(path: Path) -> npt.NDArray[np.float32]:
    """An EXR's RGBA as (H, W, 4) float32 (alpha 1 where it has only RGB)."""
    with OpenEXR.File(str(path)) as exr:
        channels = exr.channels()
        if "RGBA" in channels:
            return np.asarray(channels["RGBA"].pixels, dtype=np.float32)
        if "RGB" in channels:
            rgb = np.asarray(channels["RGB"].pixels, dtype=np.float32)
            return np.concatenate([rgb, np.ones_like(rgb[..., :1])], axis=-1)
    raise ValueError(f"{path}: no RGBA or RGB channels (it has {', '.join(channels)})")
