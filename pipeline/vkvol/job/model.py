"""The job file (`job.json`): the one definition of what the pipeline writes and the runner reads.

Its JSON Schema (`docs/schema/job.schema.json`) and the key tables of `docs/job-format.md` are
generated from these models (`python -m vkvol.job.schema --write`); a test fails when either is
stale, and another holds the runner's own parser to the schema key by key. The bounds come from
`shaders/include/vkvol_interface.h`, which the runner compiles in. Every file is named relative to
the job's folder, so that a job folder moved to another machine runs unchanged.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..interface import interface

__all__ = [
    "JOB_VERSION",
    "Camera",
    "Contract",
    "Explosion",
    "Image",
    "Job",
    "Lighting",
    "Render",
    "Shader",
    "Surfaces",
    "Texture",
    "Volume",
]

JOB_VERSION = 2
_LIMITS = interface()
FLT_MAX = 3.4028234663852886e38  # the runner packs values into fp32


class Contract(BaseModel):
    """A table of a contract file: unknown keys are errors, types are strict, numbers finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _array(length: int, description: str) -> Any:
    return Field(min_length=length, max_length=length, description=description)


Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Name = Annotated[str, Field(min_length=1, description="a name of the job's tables")]
# A file relative to the job's folder (a path that is absolute is taken as it is).
RelativePath = Annotated[str, Field(min_length=1)]
Positive = Annotated[float, Field(gt=0.0)]


class Shader(Contract):
    source: RelativePath | Annotated[list[RelativePath], Field(min_length=1)] = Field(
        description="one GLSL file (compute), or the vertex and the fragment shader of the raster "
        "techniques; each stage comes from the name: `*.comp.glsl`, `*.vert.glsl`, `*.frag.glsl`"
    )
    include_dirs: list[RelativePath] = Field(
        default=[], description="searched for `#include` after the including file's own folder"
    )
    defines: dict[
        Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")],
        Annotated[str, Field(pattern=r"^[^\r\n]*$")],
    ] = Field(default={}, description="`NAME: value` preprocessor definitions (see Features)")
    include_map: dict[str, RelativePath] = Field(
        default={},
        description='`{"virtual.glsl": "file.glsl"}`: `#include "virtual.glsl"` opens that file '
        "(a user volume function); errors name the real file",
    )


class Camera(Contract):
    eye: Vec3 = _array(3, "the pinhole's position")
    target: Vec3 = _array(3, "the point it looks at")
    up: Vec3 = Field(
        default=[0.0, 1.0, 0.0],
        min_length=3,
        max_length=3,
        description="need not be orthogonal to the view direction",
    )
    fov_y_deg: float = Field(gt=0.0, lt=180.0, description="the vertical field of view")


class Explosion(Contract):
    """The explosion's shape and timing (shaders/volumes/explosion.glsl), in units of the box's
    half extent and of `volume.time`."""

    start_radius: Positive = Field(description="the shell's radius at time 0")
    final_radius: Positive = Field(description="the radius it expands towards")
    expansion_time: Positive = Field(description="the time scale of the expansion")
    thickness: Positive = Field(description="the shell's thickness")
    cooling_time: Positive = Field(description="the time scale of fire cooling into smoke")
    fade_time: Positive = Field(description="the time scale of the smoke thinning out")


class Volume(Contract):
    bounds_min: Vec3 = _array(3, "the axis-aligned box's minimum corner")
    bounds_max: Vec3 = _array(3, "its maximum corner, greater on every axis")
    density: float = Field(
        ge=0.0,
        le=FLT_MAX,
        description="extinction coefficient per world unit; the procedural volumes scale their "
        "ramp's alpha by it",
    )
    color: Vec3 = Field(
        default=[1.0, 1.0, 1.0],
        min_length=3,
        max_length=3,
        description="emitted colour of the homogeneous box, the analytic media, a user function "
        "and a texture without a ramp",
    )
    lut: Name | None = Field(default=None, description="a `luts` entry: the volume's ramp")
    texture: Name | None = Field(default=None, description="a `textures` entry: the 3D texture")
    profile: Name | None = Field(
        default=None, description="a `pictures` entry: the flame's cross-section"
    )
    noise_texture: Name | None = Field(
        default=None, description="a `textures` entry: the flame's tileable noise"
    )
    skip_grid: Name | None = Field(
        default=None, description="a `textures` entry: the texture's coarse max-density grid"
    )
    gradients: Name | None = Field(
        default=None, description="a `textures` entry: the texture's baked gradients (3 channels)"
    )
    noise_freq: float = Field(default=2.0, description="the turbulence's frequency")
    noise_amp: float = Field(default=0.5, description="the turbulence's amplitude")
    distance_scale: float = Field(default=1.0, description="the fireball's ramp coordinate scale")
    octaves: int = Field(
        default=4, ge=1, le=_LIMITS.limit("octaves"), description="octaves of turbulence"
    )
    time: float = Field(default=0.0, description="the effect's time")
    time_scale: Vec3 = Field(
        default=[0.0, 0.0, 0.0],
        min_length=3,
        max_length=3,
        description="noise coordinates per unit of time (wrapped by the noise period in fp64)",
    )
    width: float = Field(
        default=0.4, gt=0.0, description="the analytic Gaussian's width (box coordinates)"
    )
    params: list[float] = Field(
        default=[],
        max_length=_LIMITS.limit("user_params"),
        description="a user volume function's numbers, `frame.user_params`",
    )
    explosion: Explosion | None = None

    @model_validator(mode="after")
    def _check_bounds(self) -> Self:
        if not all(lo < hi for lo, hi in zip(self.bounds_min, self.bounds_max, strict=True)):
            raise ValueError("bounds_max must be greater than bounds_min on every axis")
        return self


class Render(Contract):
    steps: int = Field(
        ge=1,
        le=_LIMITS.limit("steps"),
        description="samples per ray at interval midpoints (the slices technique: slices; with "
        "`VKVOL_STEP_BY_LENGTH`, the most samples per ray)",
    )
    mode: Literal["absorption", "emission-absorption"] = Field(
        default="emission-absorption",
        description="`absorption`: rgb = T x background; `emission-absorption`: a premultiplied "
        "layer",
    )
    background: Vec4 = Field(
        default=[1.0, 1.0, 1.0, 1.0],
        min_length=4,
        max_length=4,
        description="RGBA behind the volume, used by `absorption`",
    )
    step_length: Positive = Field(
        default=0.01, description="world-space step length (`VKVOL_STEP_BY_LENGTH`)"
    )
    early_exit: float = Field(
        default=1.0,
        gt=0.0,
        le=1.0,
        description="the opacity at which a ray stops (`VKVOL_FEATURE_EARLY_EXIT`), tested every "
        "`VKVOL_MARCH_UNROLL` samples",
    )
    seed: int = Field(
        default=0, ge=0, le=2**32 - 1, description="the jitter's seed (`VKVOL_FEATURE_JITTER`)"
    )
    reference_step: Positive = Field(
        default=0.01,
        description="the step length at which a classic sample's opacity is defined",
    )
    octave_limit: Positive = Field(
        default=1.0,
        le=_LIMITS.limit("octave_limit"),
        description="turbulence evaluates only the octaves whose wavelength is at least this "
        "many sample spacings, the others at their mean (`VKVOL_FEATURE_OCTAVE_LIMIT`)",
    )
    optical_step: Positive = Field(
        default=0.1,
        le=_LIMITS.limit("optical_step"),
        description="the optical depth of a step at its cell's majorant, the density times the "
        "max grid's value (`VKVOL_STEP_BY_MAJORANT`; `steps` caps the samples per ray)",
    )


class Lighting(Contract):
    direction: Vec3 = _array(3, "towards a directional light (normalised by the runner)")
    color: Vec3 = Field(
        default=[1.0, 1.0, 1.0], min_length=3, max_length=3, description="the light's radiance"
    )
    ambient: float = Field(default=0.0, description="ambient light")
    albedo: float = Field(default=1.0, description="scattering albedo")
    shadow_steps: int = Field(
        default=0,
        ge=0,
        le=_LIMITS.limit("shadow_steps"),
        description="samples of each shadow ray (`VKVOL_FEATURE_SHADOWS`)",
    )
    light_volume: int = Field(
        default=0,
        ge=0,
        le=_LIMITS.limit("light_volume"),
        description="voxels along the bounds' longest axis of the light-transmittance volume the "
        "light pass writes, which shadows the light instead of shadow rays; 0 for none "
        "(`VKVOL_FEATURE_LIGHT_VOLUME`)",
    )

    @model_validator(mode="after")
    def _check_direction(self) -> Self:
        if not any(self.direction):
            raise ValueError("direction must not be zero")
        return self

    @model_validator(mode="after")
    def _check_light_volume(self) -> Self:
        if self.light_volume == 1:
            raise ValueError("light_volume must be 0 (none) or at least 2")
        if self.light_volume > 0 and self.shadow_steps > 0:
            raise ValueError(
                "light_volume: shadows come from the light volume or from shadow rays: "
                "shadow_steps must be 0"
            )
        return self


class Surfaces(Contract):
    planes: list[Vec4] = Field(
        default=[],
        max_length=_LIMITS.limit("planes"),
        description="opaque planes `[nx, ny, nz, d]`: n.p + d = 0, n towards the free side",
    )
    boxes: list[Annotated[list[Vec3], Field(min_length=2, max_length=2)]] = Field(
        default=[],
        max_length=_LIMITS.limit("boxes"),
        description="opaque boxes `[[x0, y0, z0], [x1, y1, z1]]`",
    )


class Image(Contract):
    name: str = Field(
        pattern=r"^[A-Za-z0-9_-][A-Za-z0-9._-]{0,199}$",
        description="the stem of `DIR/NAME.exr` and `DIR/NAME.png`: letters, digits, `.`, `_`, "
        "`-` (not first `.`); unique",
    )
    technique: Literal["compute", "fragment", "slices"] = Field(
        default="compute",
        description="the compute marcher, the box proxy's fragment march, or view-aligned slices",
    )
    shader: Shader
    width: int = Field(ge=1, le=_LIMITS.limit("image_size"), description="pixels across")
    height: int = Field(ge=1, le=_LIMITS.limit("image_size"), description="pixels down")
    camera: Camera
    volume: Volume
    render: Render
    lighting: Lighting | None = None
    surfaces: Surfaces | None = None
    depth_image: RelativePath | None = Field(
        default=None,
        description="an image of the image's size whose first channel is the view depth of "
        "opaque geometry; 0 means none",
    )
    background_image: RelativePath | None = Field(
        default=None, description="an image of the image's size the volume composites over"
    )
    metadata: dict[str, Any] = Field(
        default={}, description="free-form, copied to the manifest and the EXR header"
    )


class Texture(Contract):
    path: RelativePath = Field(description="a `.vdb`, `.tif`/`.tiff` or `.raw` file")
    dims: (
        Annotated[
            list[Annotated[int, Field(ge=1, le=_LIMITS.limit("raw_dim"))]],
            Field(min_length=3, max_length=3),
        ]
        | None
    ) = Field(default=None, description="a `.raw` file's voxels along x, y, z")
    type: Literal["u8", "u16", "f32"] | None = Field(
        default=None, description="a `.raw` file's voxel type (u8 and u16 read as [0, 1])"
    )
    channels: Literal[1, 3] = Field(
        default=1, description="f32 `.raw` files: 1, or 3 for baked gradients"
    )

    @model_validator(mode="after")
    def _check_raw(self) -> Self:
        raw = self.path.lower().endswith(".raw")
        if raw and (self.dims is None or self.type is None):
            raise ValueError("a .raw file needs dims and type")
        if not raw and (self.dims is not None or self.type is not None):
            raise ValueError("dims and type are only for .raw files")
        if self.channels == 3 and self.type != "f32":
            raise ValueError("3 channels only for f32 files")
        return self


Lut = Annotated[
    list[Vec4], Field(min_length=2, max_length=_LIMITS.limit("lut_entries"))
]  # entry k is the value at u = (k + 0.5) / N, linearly filtered, clamped


class Job(Contract):
    version: Literal[2] = Field(description="the format's version; the runner reads 2")
    luts: dict[str, Lut] = Field(
        default={}, description="1D colour ramps: linear RGBA entries, entry k at (k + 0.5) / N"
    )
    textures: dict[str, Texture] = Field(default={}, description="static volumes")
    pictures: dict[str, RelativePath] = Field(
        default={}, description="2D images (EXR ...) read as linear RGBA: the flame's profile"
    )
    images: list[Image] = Field(min_length=1)

    @model_validator(mode="after")
    def _check_references(self) -> Self:
        names = [image.name for image in self.images]
        if len(set(names)) != len(names):
            raise ValueError("image names must be unique")
        tables = {"lut": self.luts, "profile": self.pictures}
        for image in self.images:
            for key in ("lut", "texture", "profile", "noise_texture", "skip_grid", "gradients"):
                name = getattr(image.volume, key)
                table = tables.get(key, self.textures)
                if name is not None and name not in table:
                    raise ValueError(f"{image.name}: volume.{key} names no entry {name!r}")
        return self
