"""The scene's tables besides the volume: `[camera]`, `[image]`, `[render]`, `[lighting]` and
`[geometry]`."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, get_args

from pydantic import Field, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

from .fields import (
    LIMITS,
    Bounds,
    Colour,
    Direction,
    Plane,
    SourceFile,
    Table,
    Vec3,
    Vec4,
    conflict,
)

__all__ = ["TECHNIQUES", "Camera", "Geometry", "Image", "Lighting", "Render"]


class Camera(Table):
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


class Image(Table):
    width: Annotated[int, Field(ge=1, le=LIMITS.limit("image_size"))]
    height: Annotated[int, Field(ge=1, le=LIMITS.limit("image_size"))]


_ONLY_CLASSIC = 'only with compositing = "classic"'


def _not_with_slices(reason: str) -> PydanticCustomError:
    return conflict('not with technique = "slices", {reason}', reason=reason)


def _false_is_none(value: Any, not_true: str) -> Any:
    """An optional number's `false` is "none", so that a sweep can have it beside numbers
    (`--param render.early_exit=false,0.99`; TOML has no null to write); `true` is an error."""
    if value is False:
        return None
    if value is True:
        raise PydanticCustomError("true_is_not_a_number", not_true + ", or false for none")
    return value


class Render(Table):
    steps: Annotated[int, Field(ge=1, le=LIMITS.limit("steps"))] = 128
    mode: Literal["absorption", "emission-absorption"] = "emission-absorption"
    background: Vec4 = [1.0, 1.0, 1.0, 1.0]
    # "compute": the marcher in a compute shader; "fragment": the talk's RayMarchPS on the box's
    # back faces; "slices": view-aligned slices blended back to front, `steps` of them. Declared
    # before the keys that slices cannot do: their validators read it from `info.data`.
    technique: Literal["compute", "fragment", "slices"] = "compute"
    # "count": `steps` samples at the midpoints of equal intervals of the chord (the talk's fixed
    # step count); "length": a fixed world-space step `step_length`, `steps` caps the samples;
    # "majorant" (a texture with its max grid): each cell of the grid a ray crosses takes equal
    # steps of at most `optical_step` optical depth at the cell's majorant, `steps` caps them.
    step_mode: Literal["count", "length", "majorant"] = "count"
    step_length: Annotated[float, Field(gt=0.0)] = 0.01
    optical_step: Annotated[float, Field(gt=0.0, le=LIMITS.limit("optical_step"))] = 0.1
    jitter: bool = False
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] = 0
    # Declared before the keys that depend on it: their validators read it from `info.data`.
    compositing: Literal["front-to-back", "classic"] = "front-to-back"
    early_exit: Annotated[float, Field(gt=0.0, le=1.0)] | None = None
    opacity_correction: bool = True
    fp16: bool = False
    reference_step: Annotated[float, Field(gt=0.0)] = 0.01
    # Turbulence evaluates only the octaves whose wavelength is at least this many sample
    # spacings, the finer ones at their mean (the fireball and the explosion); none by default.
    # `false` is none too, for sweeps.
    octave_limit: Annotated[float, Field(gt=0.0, le=LIMITS.limit("octave_limit"))] | None = None
    # The fireball and the explosion stop a sample's turbulence once the octaves so far make it
    # transparent (the rest only push it further out): the same image, fewer octaves. Kinds
    # without turbulence have nothing to stop. Off only to measure what it saves.
    noise_early_out: bool = True

    @field_validator("octave_limit", mode="before")
    @classmethod
    def _octave_limit_false_is_off(cls, value: Any) -> Any:
        return _false_is_none(value, "true is not a limit: give a number of sample spacings")

    @field_validator("step_mode")
    @classmethod
    def _step_mode_not_slices(cls, value: str, info: ValidationInfo) -> str:
        if value != "count" and info.data.get("technique") == "slices":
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
        return _false_is_none(value, "true is not a threshold: give one in (0, 1]")

    @field_validator("early_exit")
    @classmethod
    def _early_exit_not_classic(cls, value: float | None, info: ValidationInfo) -> float | None:
        if value is not None and info.data.get("compositing") == "classic":
            raise conflict('not with compositing = "classic", which has no early exit')
        if value is not None and info.data.get("technique") == "slices":
            raise _not_with_slices("which blends every slice")
        return value

    @field_validator("opacity_correction")
    @classmethod
    def _correction_only_classic(cls, value: bool, info: ValidationInfo) -> bool:
        if not value and info.data.get("compositing", "classic") != "classic":
            raise conflict(_ONLY_CLASSIC)
        return value

    @field_validator("fp16")
    @classmethod
    def _fp16_only_classic(cls, value: bool, info: ValidationInfo) -> bool:
        if value and info.data.get("compositing", "classic") != "classic":
            raise conflict(_ONLY_CLASSIC)
        return value


class Lighting(Table):
    direction: Direction  # towards the light; the runner normalises it
    color: Colour = [1.0, 1.0, 1.0]
    ambient: Annotated[float, Field(ge=0.0)] = 0.0
    albedo: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0
    shadow_steps: Annotated[int, Field(ge=0, le=LIMITS.limit("shadow_steps"))] = 0
    # Shadows from a light-transmittance volume instead of shadow rays: a grid over the bounds,
    # this many voxels along its longest axis, swept once per image away from the light and read
    # trilinearly by every sample; none by default, `false` is none too, for sweeps.
    light_volume: Annotated[int, Field(ge=2, le=LIMITS.limit("light_volume"))] | None = None

    @field_validator("light_volume", mode="before")
    @classmethod
    def _light_volume_false_is_off(cls, value: Any) -> Any:
        return _false_is_none(value, "true is not a size: give the voxels along the longest axis")

    @field_validator("light_volume")
    @classmethod
    def _light_volume_or_shadow_rays(cls, value: int | None, info: ValidationInfo) -> int | None:
        if value is not None and info.data.get("shadow_steps", 0) > 0:
            raise conflict(
                "shadows come from the light volume or from shadow rays: set shadow_steps = 0"
            )
        return value

    @property
    def shadowed(self) -> bool:
        """Whether the light is shadowed (by shadow rays or the light volume)."""
        return self.shadow_steps > 0 or self.light_volume is not None


class Geometry(Table):
    """Opaque scene geometry the volume meets (the talk's "integrating volume effects with scene
    geometry"): analytic planes and a box, a depth image, and an image behind the volume."""

    planes: Annotated[list[Plane], Field(max_length=LIMITS.limit("planes"))] = []
    # [[x0, y0, z0], [x1, y1, z1]]
    boxes: Annotated[list[Bounds], Field(max_length=LIMITS.limit("boxes"))] = []
    # The first channel is the view depth (along the view direction) of opaque geometry, 0 where
    # there is none; same size as the image.
    depth_image: SourceFile | None = None
    background_image: SourceFile | None = None  # same size as the image

    @property
    def has_surfaces(self) -> bool:
        return bool(self.planes or self.boxes)


# The ways of drawing the volume (docs/job-format.md, `technique`).
TECHNIQUES: tuple[str, ...] = get_args(Render.model_fields["technique"].annotation)
