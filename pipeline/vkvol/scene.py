"""The TOML scene schema: what a user writes, checked at the edge before anything else runs.

A scene has the tables `[camera]`, `[image]`, `[volume]` (a union on `kind`), `[render]` and the
optional `[lighting]` and `[geometry]`. Every model forbids unknown keys and is strict (no "3" for
3, no true for 1.0), so that a typo or a wrong type is an error that names the dotted key, never a
silently ignored value. The files a scene names (a user volume's `source`, a texture volume's
`file`, a flame's `profile`, the geometry's depth and background images) are resolved against the
scene file's folder and must exist; the validated scene holds their absolute paths.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import OpenEXR
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .lut import RampImageError, stops_from_image

__all__ = [
    "DEFAULT_EXPLOSION_GRADIENT",
    "DEFAULT_FIRE_GRADIENT",
    "DEFAULT_FLAME_GRADIENT",
    "TECHNIQUES",
    "VOLUME_FILE_SUFFIXES",
    "VOLUME_KINDS",
    "Camera",
    "Explosion",
    "Fireball",
    "Flame",
    "Geometry",
    "HomogeneousBox",
    "Image",
    "Lighting",
    "Render",
    "Scene",
    "SceneError",
    "TextureVolume",
    "UserVolume",
    "apply_overrides",
    "load_scene",
    "parse_override",
    "parse_scene",
]


class SceneError(Exception):
    """A scene that cannot be used; one readable line per problem, each naming the key at fault."""

    def __init__(self, problems: Sequence[str], conflict: bool = False) -> None:
        self.problems = list(problems)
        # Every problem is a combination of valid values the scene cannot have ("not with ..."):
        # a sweep's grid skips such points instead of failing.
        self.conflict = conflict
        super().__init__("\n".join(self.problems))


# ---------------------------------------------------------------------------------------------
# Field types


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


def _resolve_source(value: Any, info: ValidationInfo) -> Path:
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


SourceFile = Annotated[Path, BeforeValidator(_resolve_source)]

# The volume files the runner reads (docs/job-format.md, `textures.NAME`); like the runner, the
# suffix's case does not matter.
VOLUME_FILE_SUFFIXES: tuple[str, ...] = (".vdb", ".tif", ".tiff", ".raw")


def _suffix(path: Path) -> str:
    return path.suffix.lower()


def _resolve_volume_file(value: Any, info: ValidationInfo) -> Path:
    if isinstance(value, str | Path) and _suffix(Path(value)) not in VOLUME_FILE_SUFFIXES:
        raise PydanticCustomError("volume_file", "must be a .vdb, .tif, .tiff or .raw file")
    return _resolve_source(value, info)


VolumeFile = Annotated[Path, BeforeValidator(_resolve_volume_file)]
VoxelDims = Annotated[
    list[Annotated[int, Field(ge=1, le=16384)]], Field(min_length=3, max_length=3)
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
    path = _resolve_source(value, info)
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

# White-yellow core (HDR, rgb > 1), orange, red, dark smoke, then fully transparent from 0.95 on,
# so that the look-up, which clamps at the end of the ramp, leaks nothing outside the flame.
# Stops are [pos, r, g, b, a] in linear RGB; alpha is scaled by `density` in the shader.
DEFAULT_FIRE_GRADIENT: list[list[float]] = [
    [0.00, 6.00, 5.00, 3.00, 1.00],
    [0.25, 4.00, 2.20, 0.60, 0.90],
    [0.45, 2.00, 0.60, 0.08, 0.60],
    [0.65, 0.60, 0.10, 0.02, 0.35],
    [0.82, 0.05, 0.04, 0.04, 0.15],
    [0.95, 0.02, 0.02, 0.02, 0.00],
    [1.00, 0.02, 0.02, 0.02, 0.00],
]

# The flame's default profile is baked through this ramp, indexed by 1 - temperature: a white-
# yellow core (HDR), yellow, orange, a thin deep-red rim, and nothing at the flame's edge. A
# candle flame is thin, so its opacities are low; the profile's alpha is scaled by `density`.
DEFAULT_FLAME_GRADIENT: list[list[float]] = [
    [0.00, 9.00, 7.50, 4.50, 0.60],
    [0.25, 6.00, 3.60, 1.00, 0.50],
    [0.50, 3.20, 1.10, 0.18, 0.35],
    [0.75, 1.20, 0.22, 0.04, 0.18],
    [0.90, 0.40, 0.05, 0.02, 0.06],
    [1.00, 0.10, 0.01, 0.01, 0.00],
]

# The explosion's ramp, indexed by 1 - temperature: white-hot core (HDR), orange, deep red, then
# smoke, dark grey and grey. Unlike the fireball's, the alpha stays high at the cold end: cold
# smoke is opaque (the shader fades all of it with time instead).
DEFAULT_EXPLOSION_GRADIENT: list[list[float]] = [
    [0.00, 8.00, 6.50, 4.00, 0.90],
    [0.25, 4.50, 1.60, 0.30, 0.85],
    [0.50, 1.10, 0.14, 0.03, 0.80],
    [0.70, 0.07, 0.06, 0.055, 0.70],
    [1.00, 0.30, 0.29, 0.28, 0.60],
]

# The ways of drawing the volume (docs/job-format.md, `technique`).
TECHNIQUES: tuple[str, ...] = ("compute", "fragment", "slices")


# ---------------------------------------------------------------------------------------------
# Models


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Camera(_Table):
    eye: Vec3
    target: Vec3
    up: Vec3 = [0.0, 1.0, 0.0]
    fov_y_deg: Annotated[float, Field(gt=0.0, lt=180.0)]

    @model_validator(mode="after")
    def _check_basis(self) -> Camera:
        forward = [t - e for t, e in zip(self.target, self.eye, strict=True)]
        length = math.sqrt(sum(x * x for x in forward))
        if length == 0.0:
            raise PydanticCustomError("camera", "eye and target coincide")
        up_length = math.sqrt(sum(x * x for x in self.up))
        ux, uy, uz = self.up
        fx, fy, fz = forward
        cross = (fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux)
        # |f x up| / (|f| |up|) is the sine of the angle between them; 1e-6 rad is "parallel".
        if up_length == 0.0 or math.sqrt(sum(c * c for c in cross)) <= 1e-6 * length * up_length:
            raise PydanticCustomError("camera", "up is parallel to the view direction")
        return self


class Image(_Table):
    width: Annotated[int, Field(ge=1, le=16384)]
    height: Annotated[int, Field(ge=1, le=16384)]


class HomogeneousBox(_Table):
    kind: Literal["homogeneous-box"]
    bounds: Bounds
    density: Annotated[float, Field(ge=0.0)]
    color: Vec3 = [1.0, 1.0, 1.0]


class Fireball(_Table):
    kind: Literal["fireball"]
    bounds: Bounds
    density: Annotated[float, Field(ge=0.0)]
    noise_freq: float = 2.0
    noise_amp: float = 0.5
    distance_scale: float = 1.0
    octaves: Annotated[int, Field(ge=1, le=8)] = 4
    time: float = 0.0
    time_scale: Vec3 = [0.0, 0.7, 0.0]
    gradient: Gradient = Field(default_factory=lambda: [list(s) for s in DEFAULT_FIRE_GRADIENT])


class UserVolume(_Table):
    """A volume function in a GLSL file of the user's: `VolumeSample vkvol_volume(vec3 position)`,
    with `pc` (MarchPush) and `frame` (FrameUniform, `params` in `frame.user_params`) in scope."""

    kind: Literal["user"]
    bounds: Bounds
    density: Annotated[float, Field(ge=0.0)]
    source: SourceFile
    params: Annotated[list[float], Field(max_length=8)] = []
    color: Vec3 = [1.0, 1.0, 1.0]


ANALYTIC_SHAPES: dict[str, str] = {
    "sphere": "1",
    "linear-ramp": "2",
    "quadratic-ramp": "3",
    "gaussian": "4",
    "step-edge": "5",
}


class AnalyticVolume(_Table):
    """A medium with a closed-form image (issue #4's references), in box coordinates u in
    [-1, 1]^3: a homogeneous `sphere` (the ellipsoid inscribed in the box), a `linear-ramp`
    (1 + u.x) / 2, a `quadratic-ramp` u.x^2, a `gaussian` exp(-|u|^2 / (2 width^2)) and a
    `step-edge` (1 where u.x > 0), each times `density`. `vkvol reference` renders it exactly."""

    kind: Literal["analytic"]
    shape: Literal["sphere", "linear-ramp", "quadratic-ramp", "gaussian", "step-edge"]
    bounds: Bounds
    density: Annotated[float, Field(ge=0.0)]
    width: Annotated[float, Field(gt=0.0)] = 0.4
    color: Vec3 = [1.0, 1.0, 1.0]


def _required_for(what: str) -> PydanticCustomError:
    return PydanticCustomError("required_for", "missing (required for {what})", {"what": what})


class TextureVolume(_Table):
    """A static volume in a file (the talk's "Ray Marching Static 3D Texture"): extinction is
    `density` times the voxel value, the colour is `color`, or with a `ramp` (a transfer function
    indexed by the voxel value) the ramp's colour, its alpha scaling the extinction.

    `.raw` files need `dims` and `type`; `.raw` and TIFF files need `bounds`; an OpenVDB file's
    bounds default to its world bounds, which the job asks the runner for."""

    kind: Literal["texture"]
    file: VolumeFile
    # Declared after `file`: the validators of the keys that depend on it read it from
    # `info.data`, and run on the defaults too, so that a missing key is named.
    dims: VoxelDims | None = Field(default=None, validate_default=True)
    type: Literal["u8", "u16", "f32"] | None = Field(default=None, validate_default=True)
    bounds: Bounds | None = Field(default=None, validate_default=True)
    density: Annotated[float, Field(ge=0.0)]
    ramp: Gradient | None = None
    color: Colour | None = None  # [1, 1, 1] when there is no ramp
    # Bake a coarse max grid and skip the samples in its empty cells (same image, less work).
    empty_space_skipping: bool = False
    # Bake the density's gradients and shade the light by Lambert's law ([lighting] needed).
    gradients: bool = False

    @field_validator("dims", "type")
    @classmethod
    def _raw_only(cls, value: Any, info: ValidationInfo) -> Any:
        file = info.data.get("file")
        if file is None:  # the file itself was wrong: that is the error to report
            return value
        if _suffix(file) == ".raw" and value is None:
            raise _required_for("a .raw file")
        if _suffix(file) != ".raw" and value is not None:
            raise PydanticCustomError(
                "raw_only",
                "only for a .raw file (a {suffix} file has its own)",
                {"suffix": _suffix(file)},
            )
        return value

    @field_validator("bounds")
    @classmethod
    def _bounds_unless_vdb(cls, value: Any, info: ValidationInfo) -> Any:
        file = info.data.get("file")
        if file is not None and _suffix(file) != ".vdb" and value is None:
            raise _required_for(f"a {_suffix(file)} file, which has no world bounds")
        return value

    @field_validator("color")
    @classmethod
    def _color_without_ramp(cls, value: Any, info: ValidationInfo) -> Any:
        if value is not None and info.data.get("ramp") is not None:
            raise PydanticCustomError("conflict", "not with volume.ramp, which gives the colour")
        return value

    @property
    def emission(self) -> list[float]:
        """The emitted colour without a ramp."""
        return list(self.color) if self.color is not None else [1.0, 1.0, 1.0]


def _check_noise_cells(cells: int) -> int:
    if cells & (cells - 1):
        raise PydanticCustomError(
            "noise_cells", "must be a power of two (1, 2, 4 ... 64): the noise texture's period"
        )
    return cells


# The lattice cells across the flame's baked 64^3 noise texture: a divisor of 256 (the noise's
# own period) and at most one cell per voxel.
NoiseCells = Annotated[int, Field(ge=1, le=64), AfterValidator(_check_noise_cells)]
Positive = Annotated[float, Field(gt=0.0)]


class Flame(_Table):
    """The talk's volumetric flame (after Yury Uralsky): an image of the flame's cross-section
    revolved around the box's vertical axis, its look-up height perturbed by turbulence from a
    tileable 3D noise texture (shaders/volumes/flame.glsl). Without `profile`, a teardrop-shaped
    profile is baked through `gradient`."""

    kind: Literal["flame"]
    bounds: Bounds
    density: Annotated[float, Field(ge=0.0)]
    noise_freq: float = 1.5
    noise_strength: float = 0.2  # the talk's noiseStrength: the turbulence's height offset
    octaves: Annotated[int, Field(ge=1, le=8)] = 4
    time: float = 0.0
    time_scale: Vec3 = [0.0, -1.0, 0.0]  # the noise scrolls down, so the flame rises
    # Declared before `gradient`, whose validator reads it from `info.data`.
    profile: SourceFile | None = None
    gradient: Gradient | None = None  # DEFAULT_FLAME_GRADIENT when there is no profile
    noise_cells: NoiseCells = 8

    @field_validator("gradient")
    @classmethod
    def _gradient_without_profile(cls, value: Any, info: ValidationInfo) -> Any:
        if value is not None and info.data.get("profile") is not None:
            raise PydanticCustomError(
                "conflict", "not with volume.profile, which gives the colour and opacity"
            )
        return value

    @property
    def ramp(self) -> list[list[float]]:
        """The stops the default profile is baked through."""
        stops = self.gradient if self.gradient is not None else DEFAULT_FLAME_GRADIENT
        return [list(stop) for stop in stops]


class Explosion(_Table):
    """A fireball whose noise-displaced shell expands, cools from fire into smoke and thins out
    with time (shaders/volumes/explosion.glsl); times are in the units of `time`."""

    kind: Literal["explosion"]
    bounds: Bounds
    density: Annotated[float, Field(ge=0.0)]
    noise_freq: float = 2.0
    noise_amp: float = 0.35
    octaves: Annotated[int, Field(ge=1, le=8)] = 4
    time: Annotated[float, Field(ge=0.0)] = 1.0
    time_scale: Vec3 = [0.0, 0.5, 0.0]
    start_radius: Positive = 0.15  # in units of the box's half extent
    final_radius: Positive = 0.75
    expansion_time: Positive = 0.5
    thickness: Positive = 0.4
    cooling_time: Positive = 1.2
    fade_time: Positive = 6.0
    gradient: Gradient = Field(
        default_factory=lambda: [list(s) for s in DEFAULT_EXPLOSION_GRADIENT]
    )

    @property
    def params(self) -> list[float]:
        """`volume.params` of the job, in the order explosion.glsl reads them."""
        return [
            self.start_radius,
            self.final_radius,
            self.expansion_time,
            self.thickness,
            self.cooling_time,
            self.fade_time,
            self.time,
            0.0,
        ]


Volume = Annotated[
    HomogeneousBox | Fireball | UserVolume | TextureVolume | Flame | Explosion | AnalyticVolume,
    Field(discriminator="kind"),
]
VOLUME_KINDS: tuple[str, ...] = (
    "homogeneous-box",
    "fireball",
    "user",
    "texture",
    "flame",
    "explosion",
    "analytic",
)

_ONLY_CLASSIC = 'only with compositing = "classic"'


def _not_with_slices(reason: str) -> PydanticCustomError:
    return PydanticCustomError(
        "conflict", 'not with technique = "slices", {reason}', {"reason": reason}
    )


class Render(_Table):
    steps: Annotated[int, Field(ge=1, le=1_000_000)] = 128
    mode: Literal["absorption", "emission-absorption"] = "emission-absorption"
    background: Vec4 = [1.0, 1.0, 1.0, 1.0]
    # "compute": the marcher in a compute shader; "fragment": the talk's RayMarchPS on the box's
    # back faces; "slices": view-aligned slices blended back to front, `steps` of them. Declared
    # before the keys that slices cannot do: their validators read it from `info.data`.
    technique: Literal["compute", "fragment", "slices"] = "compute"
    # "count": `steps` samples at the midpoints of equal intervals of the chord (the talk's fixed
    # step count); "length": a fixed world-space step `step_length`, `steps` caps the samples.
    step_mode: Literal["count", "length"] = "count"
    step_length: Annotated[float, Field(gt=0.0)] = 0.01
    jitter: bool = False
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] = 0
    # Declared before the keys that depend on it: their validators read it from `info.data`.
    compositing: Literal["front-to-back", "classic"] = "front-to-back"
    early_exit: Annotated[float, Field(gt=0.0, le=1.0)] | None = None
    opacity_correction: bool = True
    fp16: bool = False
    reference_step: Annotated[float, Field(gt=0.0)] = 0.01

    @field_validator("step_mode")
    @classmethod
    def _step_mode_not_slices(cls, value: str, info: ValidationInfo) -> str:
        if value == "length" and info.data.get("technique") == "slices":
            raise _not_with_slices("whose steps are the slice count")
        return value

    @field_validator("jitter")
    @classmethod
    def _jitter_not_slices(cls, value: bool, info: ValidationInfo) -> bool:
        if value and info.data.get("technique") == "slices":
            raise _not_with_slices("whose samples lie on fixed planes")
        return value

    @field_validator("compositing")
    @classmethod
    def _classic_not_slices(cls, value: str, info: ValidationInfo) -> str:
        if value == "classic" and info.data.get("technique") == "slices":
            raise _not_with_slices("which composites by blending the slices")
        return value

    @field_validator("early_exit", mode="before")
    @classmethod
    def _early_exit_false_is_off(cls, value: Any) -> Any:
        # `false` is "no early exit", so that a sweep can have it beside thresholds
        # (`--param render.early_exit=false,0.99`); TOML has no null to write.
        if value is False:
            return None
        if value is True:
            raise PydanticCustomError(
                "early_exit_true", "true is not a threshold: give one in (0, 1], or false for none"
            )
        return value

    @field_validator("early_exit")
    @classmethod
    def _early_exit_not_classic(cls, value: float | None, info: ValidationInfo) -> float | None:
        if value is not None and info.data.get("compositing") == "classic":
            raise PydanticCustomError(
                "conflict", 'not with compositing = "classic", which has no early exit'
            )
        if value is not None and info.data.get("technique") == "slices":
            raise _not_with_slices("which blends every slice")
        return value

    @field_validator("opacity_correction")
    @classmethod
    def _correction_only_classic(cls, value: bool, info: ValidationInfo) -> bool:
        if not value and info.data.get("compositing", "classic") != "classic":
            raise PydanticCustomError("conflict", _ONLY_CLASSIC)
        return value

    @field_validator("fp16")
    @classmethod
    def _fp16_only_classic(cls, value: bool, info: ValidationInfo) -> bool:
        if value and info.data.get("compositing", "classic") != "classic":
            raise PydanticCustomError("conflict", _ONLY_CLASSIC)
        return value


class Lighting(_Table):
    direction: Direction  # towards the light; the runner normalises it
    color: Colour = [1.0, 1.0, 1.0]
    ambient: Annotated[float, Field(ge=0.0)] = 0.0
    albedo: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0
    shadow_steps: Annotated[int, Field(ge=0, le=4096)] = 0


def _check_plane(plane: list[float]) -> list[float]:
    if not any(plane[:3]):
        raise PydanticCustomError("plane", "the normal (the first three numbers) must not be zero")
    return plane


# n.p + d = 0 is the surface, the normal n pointing towards the free side (the runner
# normalises it).
Plane = Annotated[Vec4, AfterValidator(_check_plane)]


class Geometry(_Table):
    """Opaque scene geometry the volume meets (the talk's "integrating volume effects with scene
    geometry"): analytic planes and a box, a depth image, and an image behind the volume."""

    planes: Annotated[list[Plane], Field(max_length=2)] = []
    boxes: Annotated[list[Bounds], Field(max_length=1)] = []  # [[x0, y0, z0], [x1, y1, z1]]
    # The first channel is the view depth (along the view direction) of opaque geometry, 0 where
    # there is none; same size as the image.
    depth_image: SourceFile | None = None
    background_image: SourceFile | None = None  # same size as the image

    @property
    def has_surfaces(self) -> bool:
        return bool(self.planes or self.boxes)


def _image_size(path: Path) -> tuple[int, int] | None:
    """(width, height) of an EXR or PNG file from its header; None for other formats (the runner
    checks those) and for files that cannot be read as one (the runner names them)."""
    suffix = _suffix(path)
    try:
        if suffix == ".exr":
            with OpenEXR.File(str(path), header_only=True) as exr:
                (x0, y0), (x1, y1) = exr.header()["dataWindow"]
            return int(x1) - int(x0) + 1, int(y1) - int(y0) + 1
        if suffix == ".png":
            head = path.read_bytes()[:24]
            if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
                return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    except (OSError, RuntimeError, KeyError, TypeError, ValueError):
        return None
    return None


def _keyed_error(key: str, value: Any, message: str) -> PydanticCustomError:
    """An error of the whole scene that belongs to one key (`key = value: message`)."""
    return PydanticCustomError(
        "keyed", "{message}", {"key": key, "value": value, "message": message}
    )


SWEEP_METRICS: tuple[str, ...] = ("flip", "rmse", "max_abs")
SWEEP_REFERENCES: tuple[str, ...] = ("auto", "closed-form", "fp64", "converged")


class Sweep(_Table):
    """`vkvol sweep`'s defaults (issue #5); `vkvol render` ignores the table."""

    # Swept key -> its values, or "START:STOP:COUNT"; --param replaces the whole table.
    params: dict[str, list[Any] | str] = Field(default_factory=dict)
    zip: bool = False  # pair the values instead of the grid product
    repeat: Annotated[int, Field(ge=1, le=100)] = 3  # timed renders per point (their median)
    warm_up: bool = True  # one untimed render per point first
    # The error budget of the recommendation: one metric and its bound.
    budget: dict[Literal["flip", "rmse", "max_abs"], Annotated[float, Field(gt=0.0)]] = Field(
        default_factory=lambda: {"flip": 0.01}
    )
    # What the points are scored against: "closed-form" (homogeneous box, analytic media), "fp64"
    # (the CPU integrator), "converged" (a compute render at reference_steps, checked against
    # twice as many), or "auto": the first of these the scene has.
    reference: Literal["auto", "closed-form", "fp64", "converged"] = "auto"
    reference_steps: Annotated[int, Field(ge=1, le=1_000_000)] = 1024
    reference_tolerance: Annotated[float, Field(gt=0.0)] = 1e-3
    # The shadow rays of every reference when any point has shadow rays.
    reference_shadow_steps: Annotated[int, Field(ge=1, le=4096)] = 64

    @field_validator("budget")
    @classmethod
    def _one_budget(cls, value: dict[str, float]) -> dict[str, float]:
        if len(value) != 1:
            raise PydanticCustomError("one_budget", "must have exactly one of flip, rmse, max_abs")
        return value


class Scene(_Table):
    camera: Camera
    image: Image
    volume: Volume
    render: Render = Field(default_factory=Render)
    lighting: Lighting | None = None
    geometry: Geometry | None = None
    sweep: Sweep | None = None

    @model_validator(mode="after")
    def _check_texture_features(self) -> Scene:
        volume = self.volume
        if not isinstance(volume, TextureVolume):
            return self
        if volume.gradients and self.lighting is None:
            raise _keyed_error(
                "volume.gradients", True, "shades the light: it needs a [lighting] table"
            )
        if volume.empty_space_skipping:
            if self.render.compositing == "classic":
                raise _keyed_error(
                    "volume.empty_space_skipping",
                    True,
                    'not with render.compositing = "classic", which marches back to front',
                )
            if self.render.technique == "slices":
                raise _keyed_error(
                    "volume.empty_space_skipping",
                    True,
                    'not with render.technique = "slices", which draws every slice',
                )
            if volume.ramp is not None and volume.ramp[0][0] == 0.0 and volume.ramp[0][4] > 0.0:
                raise _keyed_error(
                    "volume.empty_space_skipping",
                    True,
                    "the ramp is not transparent at value 0, so empty cells are not empty",
                )
        return self

    @model_validator(mode="after")
    def _check_geometry(self) -> Scene:
        geometry = self.geometry
        if geometry is None:
            return self
        technique = self.render.technique
        if geometry.background_image is not None and technique != "compute":
            why = {
                "slices": "which draws nothing where no slice covers a pixel",
                "fragment": "which draws only the pixels the box covers",
            }[technique]
            raise _keyed_error(
                "geometry.background_image",
                str(geometry.background_image),
                f'not with render.technique = "{technique}", {why}',
            )
        size = (self.image.width, self.image.height)
        for key in ("depth_image", "background_image"):
            path = getattr(geometry, key)
            found = None if path is None else _image_size(path)
            if found is not None and found != size:
                raise _keyed_error(
                    f"geometry.{key}",
                    str(path),
                    f"is {found[0]}x{found[1]}, the image is {size[0]}x{size[1]}",
                )
        return self


# ---------------------------------------------------------------------------------------------
# Loading, overrides and error messages


def parse_override(text: str) -> tuple[list[str], Any]:
    """`volume.density=2.5` -> (["volume", "density"], 2.5).

    The value is read as a TOML value (numbers, booleans, strings in quotes, arrays); anything
    that is not one is taken as a plain string, so `render.mode=absorption` works unquoted.
    """
    key, sep, raw = text.partition("=")
    path = key.strip().split(".")
    if not sep or not all(part.strip() for part in path):
        raise SceneError([f"--set {text}: expected KEY=VALUE with a dotted KEY, e.g. steps=64"])
    path = [part.strip() for part in path]
    raw = raw.strip()
    try:
        parsed = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        return path, raw
    if list(parsed) != ["v"]:
        return path, raw
    return path, parsed["v"]


def apply_overrides(raw: dict[str, Any], overrides: Iterable[str]) -> list[str]:
    """Apply `--set` overrides to the raw TOML dict in place; returns the dotted keys set."""
    keys = []
    for text in overrides:
        path, value = parse_override(text)
        table = raw
        for depth, part in enumerate(path[:-1]):
            child = table.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(path[: depth + 1])
                raise SceneError([f"--set {text}: {where} is not a table"])
            table = child
        table[path[-1]] = value
        keys.append(".".join(path))
    return keys


def _format_value(value: Any) -> str:
    """A value the way it would be written in TOML, for error messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_format_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_format_value(v)}" for k, v in value.items()) + "}"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _dotted(loc: tuple[int | str, ...]) -> str:
    """('volume', 'fireball', 'gradient', 2) -> 'volume.gradient[2]'."""
    parts = list(loc)
    # A discriminated union puts the tag into the location; the user never wrote it.
    if len(parts) >= 2 and parts[0] == "volume" and parts[1] in VOLUME_KINDS:
        del parts[1]
    text = ""
    for part in parts:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def _describe(error: Mapping[str, Any]) -> tuple[str, bool]:
    """A short message for one pydantic error, and whether to show the offending value."""
    kind = error["type"]
    ctx = error.get("ctx", {})
    simple: dict[str, str] = {
        "extra_forbidden": "unknown key",
        "missing": "missing (required)",
        "int_type": "must be an integer",
        "float_type": "must be a number",
        "string_type": "must be a string",
        "bool_type": "must be true or false",
        "finite_number": "must be a finite number",
        "list_type": "must be an array",
        "model_type": "must be a table",
        "model_attributes_type": "must be a table",
        "dict_type": "must be a table",
    }
    if kind in simple:
        return simple[kind], kind not in ("extra_forbidden", "missing")
    if kind in ("required_for", "keyed"):
        return str(error["msg"]), False
    comparisons = {
        "greater_than_equal": (">=", "ge"),
        "greater_than": (">", "gt"),
        "less_than_equal": ("<=", "le"),
        "less_than": ("<", "lt"),
    }
    if kind in comparisons:
        op, name = comparisons[kind]
        limit = ctx[name]
        if isinstance(limit, float) and limit.is_integer():
            limit = int(limit)
        return f"must be {op} {limit}", True
    if kind == "literal_error":
        return f"must be {ctx['expected']}".replace("'", '"'), True
    if kind == "too_short":
        return f"needs at least {ctx['min_length']} items, has {ctx['actual_length']}", True
    if kind == "too_long":
        return f"takes at most {ctx['max_length']} items, has {ctx['actual_length']}", True
    if kind == "union_tag_not_found":
        return f"missing key kind (one of {', '.join(map(json.dumps, VOLUME_KINDS))})", False
    if kind == "union_tag_invalid":
        return f"unknown kind; must be one of {', '.join(map(json.dumps, VOLUME_KINDS))}", False
    return str(error["msg"]), True


def _overlaps(key: str, other: str) -> bool:
    """Whether one dotted key is the other or lies inside it ("camera" and "camera.eye")."""
    short, long = sorted((key, other), key=len)
    return long == short or long.startswith((short + ".", short + "["))


def _format_errors(error: ValidationError, origin: str, overridden: Sequence[str]) -> list[str]:
    problems = []
    for item in error.errors(include_url=False):
        key = _dotted(item["loc"])
        message, show_value = _describe(item)
        if item["type"] == "keyed":
            key = item["ctx"]["key"]
            head = f"{key} = {_format_value(item['ctx']['value'])}"
        elif item["type"] == "union_tag_invalid":
            key, value = f"{key}.kind", item["input"].get("kind")
            head = f"{key} = {_format_value(value)}"
        elif show_value and not isinstance(item["input"], Mapping):
            head = (
                f"{key} = {_format_value(item['input'])}" if key else _format_value(item["input"])
            )
        else:
            head = key
        line = f"{origin}: {head}: {message}" if head else f"{origin}: {message}"
        if any(_overlaps(key, k) for k in overridden):
            line += " (from --set)"
        problems.append(line)
    return problems


def parse_scene(
    raw: Mapping[str, Any],
    origin: str = "<scene>",
    overrides: Iterable[str] = (),
    base_dir: str | Path | None = None,
) -> Scene:
    """Validate a raw TOML dict (after applying `overrides`); errors name `origin` and the key.

    Relative file paths in the scene (`volume.source`, `geometry.depth_image` ...) are resolved
    against `base_dir`, the scene file's folder; without one, against the working directory.
    """
    data = copy.deepcopy(dict(raw))  # overrides never change the caller's dict
    try:
        overridden = apply_overrides(data, overrides)
    except SceneError as error:
        raise SceneError([f"{origin}: {p}" for p in error.problems]) from None
    base = Path.cwd() if base_dir is None else Path(base_dir).absolute()
    try:
        return Scene.model_validate(data, context={"base_dir": base})
    except ValidationError as error:
        conflict = all(_is_conflict(item) for item in error.errors(include_url=False))
        raise SceneError(_format_errors(error, origin, overridden), conflict) from None


def _is_conflict(item: Mapping[str, Any]) -> bool:
    return item["type"] == "conflict" or (
        item["type"] == "keyed" and str(item["msg"]).startswith("not with")
    )


def load_scene(path: str | Path, overrides: Iterable[str] = ()) -> Scene:
    """Read and validate a TOML scene file; every failure is a SceneError naming the file.

    Relative paths in it, `--set` ones included, are relative to the file's folder.
    """
    origin = str(path)
    try:
        with open(path, "rb") as file:
            raw = tomllib.load(file)
    except OSError as error:
        raise SceneError([f"{origin}: cannot read: {error.strerror or error}"]) from None
    except tomllib.TOMLDecodeError as error:
        raise SceneError([f"{origin}: invalid TOML: {error}"]) from None
    except UnicodeDecodeError as error:
        raise SceneError([f"{origin}: invalid TOML: not UTF-8 ({error.reason})"]) from None
    return parse_scene(raw, origin, overrides, base_dir=Path(path).absolute().parent)
