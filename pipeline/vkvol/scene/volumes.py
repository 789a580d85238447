"""The seven volume kinds of a scene's `[volume]` table, a union on `kind`."""

from __future__ import annotations

from typing import Annotated, Any, Literal, get_args

from pydantic import AfterValidator, Field, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

from .fields import (
    LIMITS,
    Bounds,
    Colour,
    Density,
    Gradient,
    Octaves,
    Positive,
    SourceFile,
    Table,
    Vec3,
    VolumeFile,
    VoxelDims,
    conflict,
    keyed_error,
    required_for,
    suffix,
)
from .gradients import DEFAULT_EXPLOSION_GRADIENT, DEFAULT_FIRE_GRADIENT, DEFAULT_FLAME_GRADIENT

__all__ = [
    "VOLUME_KINDS",
    "AnalyticVolume",
    "Explosion",
    "Fireball",
    "Flame",
    "HomogeneousBox",
    "TextureVolume",
    "UserVolume",
    "Volume",
]


class HomogeneousBox(Table):
    kind: Literal["homogeneous-box"]
    bounds: Bounds
    density: Density
    color: Vec3 = [1.0, 1.0, 1.0]


class Fireball(Table):
    kind: Literal["fireball"]
    bounds: Bounds
    density: Density
    noise_freq: float = 2.0
    noise_amp: float = 0.5
    distance_scale: float = 1.0
    octaves: Octaves = 4
    time: float = 0.0
    time_scale: Vec3 = [0.0, 0.7, 0.0]
    gradient: Gradient = Field(default_factory=lambda: [list(s) for s in DEFAULT_FIRE_GRADIENT])


class UserVolume(Table):
    """A volume function in a GLSL file of the user's: `VolumeSample vkvol_volume(vec3 position)`,
    with `pc` (MarchPush) and `frame` (FrameUniform; `params` are `frame.user_params`) in scope."""

    kind: Literal["user"]
    bounds: Bounds
    density: Density
    source: SourceFile
    params: Annotated[list[float], Field(max_length=LIMITS.limit("user_params"))] = []
    color: Vec3 = [1.0, 1.0, 1.0]


class AnalyticVolume(Table):
    """A medium with a closed-form image (vkvol.cpu.closed_form), in box coordinates u in
    [-1, 1]^3: a homogeneous `sphere` (the ellipsoid inscribed in the box), a `linear-ramp`
    (1 + u.x) / 2, a `quadratic-ramp` u.x^2, a `gaussian` exp(-|u|^2 / (2 width^2)) and a
    `step-edge` (1 where u.x > 0), each times `density`. `vkvol reference` renders it exactly."""

    kind: Literal["analytic"]
    shape: Literal[tuple(LIMITS.analytic_shapes)]  # type: ignore[valid-type]
    bounds: Bounds
    density: Density
    width: Annotated[float, Field(gt=0.0)] = 0.4
    color: Vec3 = [1.0, 1.0, 1.0]


class TextureVolume(Table):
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
    density: Density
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
        if suffix(file) == ".raw" and value is None:
            raise required_for("a .raw file")
        if suffix(file) != ".raw" and value is not None:
            raise PydanticCustomError(
                "raw_only",
                "only for a .raw file (a {suffix} file has its own)",
                {"suffix": suffix(file)},
            )
        return value

    @field_validator("bounds")
    @classmethod
    def _bounds_unless_vdb(cls, value: Any, info: ValidationInfo) -> Any:
        file = info.data.get("file")
        if file is not None and suffix(file) != ".vdb" and value is None:
            raise required_for(f"a {suffix(file)} file, which has no world bounds")
        return value

    @field_validator("color")
    @classmethod
    def _color_without_ramp(cls, value: Any, info: ValidationInfo) -> Any:
        if value is not None and info.data.get("ramp") is not None:
            raise conflict("not with volume.ramp, which gives the colour")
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


class Flame(Table):
    """The talk's volumetric flame (after Yury Uralsky): an image of the flame's cross-section
    revolved around the box's vertical axis, its look-up height perturbed by turbulence from a
    tileable 3D noise texture (shaders/volumes/flame.glsl). Without `profile`, a teardrop-shaped
    profile is baked through `gradient`."""

    kind: Literal["flame"]
    bounds: Bounds
    density: Density
    noise_freq: float = 1.5
    # The talk's noiseStrength: how far the turbulence moves the profile's look-up height (the
    # amplitude of the noise, as for the other procedural kinds).
    noise_amp: float = 0.2
    octaves: Octaves = 4
    time: float = 0.0
    time_scale: Vec3 = [0.0, -1.0, 0.0]  # the noise scrolls down, so the flame rises
    # Declared before `gradient`, whose validator reads it from `info.data`.
    profile: SourceFile | None = None
    gradient: Gradient | None = None  # DEFAULT_FLAME_GRADIENT when there is no profile
    noise_cells: NoiseCells = 8

    @model_validator(mode="before")
    @classmethod
    def _renamed_keys(cls, data: Any) -> Any:
        if isinstance(data, dict) and "noise_strength" in data:
            raise keyed_error(
                "volume.noise_strength",
                data["noise_strength"],
                "renamed: write volume.noise_amp (the noise amplitude, as for every kind)",
            )
        return data

    @field_validator("gradient")
    @classmethod
    def _gradient_without_profile(cls, value: Any, info: ValidationInfo) -> Any:
        if value is not None and info.data.get("profile") is not None:
            raise conflict("not with volume.profile, which gives the colour and opacity")
        return value

    @property
    def ramp(self) -> list[list[float]]:
        """The stops the default profile is baked through."""
        stops = self.gradient if self.gradient is not None else DEFAULT_FLAME_GRADIENT
        return [list(stop) for stop in stops]


class Explosion(Table):
    """A fireball whose noise-displaced shell expands, cools from fire into smoke and thins out
    with time (shaders/volumes/explosion.glsl); times are in the units of `time`."""

    kind: Literal["explosion"]
    bounds: Bounds
    density: Density
    noise_freq: float = 2.0
    noise_amp: float = 0.35
    octaves: Octaves = 4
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


Volume = Annotated[
    HomogeneousBox | Fireball | UserVolume | TextureVolume | Flame | Explosion | AnalyticVolume,
    Field(discriminator="kind"),
]
# The kinds as the scene spells them; their ids are the interface header's (a test checks that
# the two lists agree).
VOLUME_KINDS: tuple[str, ...] = tuple(
    get_args(model.model_fields["kind"].annotation)[0] for model in get_args(get_args(Volume)[0])
)
