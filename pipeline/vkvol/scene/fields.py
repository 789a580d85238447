"""The field types of the scene schema: vectors, colours, directions, bounds, files resolved against
the scene's folder, gradients (stops or a ramp image), each with one clear message when wrong."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, ValidationInfo
from pydantic_core import PydanticCustomError

from ..interface import interface
from ..lut import RampImageError, stops_from_image

LIMITS = interface()


class Table(BaseModel):
    """A table of the scene: unknown keys are errors, types are strict (no "3" for 3, no true for
    1.0), and numbers are finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def required_for(what: str) -> PydanticCustomError:
    return PydanticCustomError("required_for", "missing (required for {what})", {"what": what})


def keyed_error(key: str, value: Any, message: str) -> PydanticCustomError:
    """An error of the whole scene that belongs to one key (`key = value: message`)."""
    return PydanticCustomError(
        "keyed", "{message}", {"key": key, "value": value, "message": message}
    )


def conflict(message: str, **context: Any) -> PydanticCustomError:
    """A combination of valid values the scene cannot have ("not with ..."): a sweep's grid
    skips such points instead of failing."""
    return PydanticCustomError("conflict", message, context)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _vector(length: int) -> Callable[[Any], list[float]]:
    """A validator for a list of exactly `length` finite numbers, with one clear message."""

    def check(value: Any) -> list[float]:
        if (
            not isinstance(value, list | tuple)
            or len(value) != length
            or not all(_is_number(x) and math.isfinite(x) for x in value)
        ):
            raise PydanticCustomError(
                "vector", "must be a list of {length} finite numbers", {"length": length}
            )
        return [float(x) for x in value]

    return check


Vec3 = Annotated[list[float], BeforeValidator(_vector(3))]
Vec4 = Annotated[list[float], BeforeValidator(_vector(4))]
Stop = Annotated[list[float], BeforeValidator(_vector(5))]


def _check_non_negative(vector: list[float]) -> list[float]:
    if min(vector) < 0.0:
        raise PydanticCustomError("vector", "every component must be >= 0")
    return vector


def _check_not_zero(vector: list[float]) -> list[float]:
    if not any(vector):
        raise PydanticCustomError("vector", "must not be zero (it is a direction)")
    return vector


Colour = Annotated[Vec3, AfterValidator(_check_non_negative)]
Direction = Annotated[Vec3, AfterValidator(_check_not_zero)]


def resolve_source(value: Any, info: ValidationInfo) -> Path:
    """A user file: relative to the scene file's folder (`base_dir` in the validation context,
    else the working directory), made absolute, and required to be an existing file."""
    if not isinstance(value, str | Path):
        raise PydanticCustomError("string_type", "must be a string")
    context = info.context if isinstance(info.context, Mapping) else {}
    base = Path(context.get("base_dir") or Path.cwd())
    try:
        path = Path(value)
        path = (path if path.is_absolute() else base / path).resolve()
        exists, is_file = path.exists(), path.is_file()
    except (OSError, ValueError) as error:  # a NUL in the name, a path too long, ...
        raise PydanticCustomError(
            "source", "cannot use this path: {error}", {"error": str(error)}
        ) from None
    if not exists:
        raise PydanticCustomError("source", "file not found: {path}", {"path": str(path)})
    if not is_file:
        raise PydanticCustomError("source", "not a file: {path}", {"path": str(path)})
    return path


SourceFile = Annotated[Path, BeforeValidator(resolve_source)]

# The volume files the runner reads (docs/job-format.md, `textures.NAME`); like the runner, the
# suffix's case does not matter.
VOLUME_FILE_SUFFIXES: tuple[str, ...] = (".vdb", ".tif", ".tiff", ".raw")


def suffix(path: Path) -> str:
    return path.suffix.lower()


# The first bytes of the volume files the runner reads through OpenImageIO, whose answer for a
# file that has none of them is "could not find a format reader": such a file is named here.
_TIFF = ("a TIFF file", "a TIFF header, II*\\0 or MM\\0*", (b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"))
_SIGNATURES: dict[str, tuple[str, str, tuple[bytes, ...]]] = {
    # OPENVDB_MAGIC, 0x56444220, as the little-endian int64 that OpenVDB writes first.
    ".vdb": ("an OpenVDB file", "OpenVDB's magic number, 20 42 44 56 00 00 00 00",
             (b" BDV\0\0\0\0",)),
    ".tif": _TIFF,  # classic TIFF, and BigTIFF (II+ / MM+)
    ".tiff": _TIFF,
}  # fmt: skip


def _check_signature(path: Path) -> Path:
    """A .vdb or TIFF file that does not begin as one is refused, naming the format."""
    if suffix(path) not in _SIGNATURES:
        return path
    name, signature, heads = _SIGNATURES[suffix(path)]
    try:
        with open(path, "rb") as file:
            head = file.read(8)
    except OSError:
        return path  # the runner names a file it cannot read
    if not head:
        raise PydanticCustomError("volume_file", "is empty, not {name}", {"name": name})
    if not head.startswith(heads):
        raise PydanticCustomError(
            "volume_file",
            "not {name} (it does not begin with {signature})",
            {"name": name, "signature": signature},
        )
    return path


def _resolve_volume_file(value: Any, info: ValidationInfo) -> Path:
    if isinstance(value, str | Path) and suffix(Path(value)) not in VOLUME_FILE_SUFFIXES:
        raise PydanticCustomError("volume_file", "must be a .vdb, .tif, .tiff or .raw file")
    return _check_signature(resolve_source(value, info))


VolumeFile = Annotated[Path, BeforeValidator(_resolve_volume_file)]
VoxelDims = Annotated[
    list[Annotated[int, Field(ge=1, le=LIMITS.limit("raw_dim"))]],
    Field(min_length=3, max_length=3),
]


def _check_bounds(bounds: list[list[float]]) -> list[list[float]]:
    low, high = bounds
    for axis, lo, hi in zip("xyz", low, high, strict=True):
        if not lo < hi:
            raise PydanticCustomError(
                "bounds",
                "min must be < max on every axis ({axis}: {lo} >= {hi})",
                {"axis": axis, "lo": lo, "hi": hi},
            )
    return bounds


Bounds = Annotated[list[Vec3], Field(min_length=2, max_length=2), AfterValidator(_check_bounds)]


def _check_gradient(stops: list[list[float]]) -> list[list[float]]:
    previous = -math.inf
    for index, (pos, r, g, b, a) in enumerate(stops):
        if not 0.0 <= pos <= 1.0:
            raise PydanticCustomError(
                "gradient",
                "stop {index}: pos {pos} is outside [0, 1]",
                {"index": index, "pos": pos},
            )
        if not pos > previous:
            raise PydanticCustomError(
                "gradient",
                "stop {index}: pos {pos} does not increase strictly",
                {"index": index, "pos": pos},
            )
        if min(r, g, b) < 0.0:
            raise PydanticCustomError(
                "gradient", "stop {index}: rgb must be >= 0 (HDR > 1 is fine)", {"index": index}
            )
        if not 0.0 <= a <= 1.0:
            raise PydanticCustomError(
                "gradient", "stop {index}: alpha {a} is outside [0, 1]", {"index": index, "a": a}
            )
        previous = pos
    return stops


def _ramp_image(value: Any, info: ValidationInfo) -> Any:
    """A gradient given as an image file (relative to the scene's folder) becomes its stops."""
    if not isinstance(value, str):
        return value
    path = resolve_source(value, info)
    try:
        return stops_from_image(path)
    except (RampImageError, OSError) as error:
        raise PydanticCustomError("ramp_image", "{error}", {"error": str(error)}) from None


# Stops [pos, r, g, b, a], or the path of a ramp image (EXR or TIFF) whose middle row they come
# from.
Gradient = Annotated[
    list[Stop],
    BeforeValidator(_ramp_image),
    Field(min_length=2),
    AfterValidator(_check_gradient),
]


Positive = Annotated[float, Field(gt=0.0)]
Density = Annotated[float, Field(ge=0.0)]
Octaves = Annotated[int, Field(ge=1, le=LIMITS.limit("octaves"))]


def _check_plane(plane: list[float]) -> list[float]:
    if not any(plane[:3]):
        raise PydanticCustomError("plane", "the normal (the first three numbers) must not be zero")
    return plane


# n.p + d = 0 is the surface, the normal n pointing towards the free side (the runner
# normalises it).
Plane = Annotated[Vec4, AfterValidator(_check_plane)]
