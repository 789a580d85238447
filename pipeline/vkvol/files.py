"""The one way the pipeline writes a file: to a temporary name beside it, flushed to disk, then
renamed over it, so that a reader (or a resumed run) never sees a half-written file; the one
lock that writers of a shared folder take. Also RGBA EXR images in and out, for every module
that reads or writes one."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # numpy and OpenEXR load with the first array or image written or read
    import numpy as np
    import numpy.typing as npt

__all__ = [
    "LockHeld",
    "atomic_path",
    "exclusive_lock",
    "copy_file",
    "read_rgba",
    "write_array",
    "write_bytes",
    "write_json",
    "write_rgba",
    "write_text",
]


def _sync(path: Path) -> None:
    with open(path, "rb") as file:
        os.fsync(file.fileno())


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside `path` (same suffix, so that writers that go by the extension
    pick the right format) for the block to write; flushed to disk and renamed onto `path` when
    the block succeeds, removed when it fails. Folders are made."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.stem}.{secrets.token_hex(6)}.tmp{path.suffix}")
    try:
        yield temporary
        _sync(temporary)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


class LockHeld(OSError):
    """Another process holds the lock (asked for without waiting)."""


@contextlib.contextmanager
def exclusive_lock(path: Path, *, wait: bool = True) -> Iterator[None]:
    """An exclusive flock on `path` for the block: a folder (which leaves nothing in it) or a
    lock file, made when missing. It goes with the process however that ends. Without `wait`,
    LockHeld when another process holds it."""
    flags = os.O_RDONLY if path.is_dir() else os.O_RDWR | os.O_CREAT
    descriptor = os.open(path, flags, 0o644)
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            raise LockHeld(f"{path} is locked by another process") from None
        yield
    finally:
        os.close(descriptor)


def write_bytes(path: Path, data: bytes) -> Path:
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)
    return path


def write_text(path: Path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: Path, value: Any) -> Path:
    return write_text(path, json.dumps(value, indent=2, allow_nan=False) + "\n")


def write_array(path: Path, values: npt.ArrayLike, dtype: str = "<f4") -> Path:
    """An array's C-order bytes as `dtype` (little-endian f32 by default): a raw volume file."""
    with atomic_path(path) as temporary:
        import numpy as np

        np.ascontiguousarray(values, dtype=dtype).tofile(temporary)
    return path


def copy_file(source: Path, path: Path) -> Path:
    with atomic_path(path) as temporary:
        shutil.copyfile(source, temporary)
    return path


def write_rgba(path: Path, rgba: npt.NDArray[Any]) -> Path:
    """A (H, W, 4) image as a 32-bit float RGBA EXR, ZIP-compressed, top row first."""
    import numpy as np
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    pixels = np.ascontiguousarray(rgba, dtype=np.float32)
    with atomic_path(path) as temporary, OpenEXR.File(header, {"RGBA": pixels}) as exr:
        exr.write(str(temporary))
    return path


def read_rgba(path: Path) -> npt.NDArray[np.float32]:
    """An EXR's RGBA as (H, W, 4) float32 (alpha 1 where it has only RGB)."""
    import numpy as np
    import OpenEXR

    with OpenEXR.File(str(path)) as exr:
        channels = exr.channels()
        if "RGBA" in channels:
            return np.asarray(channels["RGBA"].pixels, dtype=np.float32)
        if "RGB" in channels:
            rgb = np.asarray(channels["RGB"].pixels, dtype=np.float32)
            return np.concatenate([rgb, np.ones_like(rgb[..., :1])], axis=-1)
    raise ValueError(f"{path}: no RGBA or RGB channels (it has {', '.join(channels)})")
