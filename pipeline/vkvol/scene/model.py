"""The scene: its tables, and the checks that span them (a texture's features with the render
and lighting, geometry images with the technique and the image size)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator

from ..lut import LUT_SIZE, bake_gradient
from .fields import Table, keyed_error, suffix
from .sweep_table import Sweep
from .tables import Camera, Geometry, Image, Lighting, Render
from .volumes import TextureVolume, Volume

# The volume kinds whose shaders sum octaves of turbulence (render.octave_limit limits them).
TURBULENT_KINDS = ("fireball", "explosion")

__all__ = ["Scene"]


def _image_size(path: Path) -> tuple[int, int] | None:
    """(width, height) of an EXR or PNG file from its header; None for other formats (the runner
    checks those) and for files that cannot be read as one (the runner names them)."""
    kind = suffix(path)
    try:
        if kind == ".exr":
            import OpenEXR  # loaded for a scene with an EXR image only

            with OpenEXR.File(str(path), header_only=True) as exr:
                (x0, y0), (x1, y1) = exr.header()["dataWindow"]
            return int(x1) - int(x0) + 1, int(y1) - int(y0) + 1
        if kind == ".png":
            head = path.read_bytes()[:24]
            if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
                return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    except (OSError, RuntimeError, KeyError, TypeError, ValueError):
        return None
    return None


class Scene(Table):
    camera: Camera
    image: Image
    volume: Volume
    render: Render = Field(default_factory=Render)
    lighting: Lighting | None = None
    geometry: Geometry | None = None
    sweep: Sweep | None = None

    @model_validator(mode="after")
    def _check_octave_limit(self) -> Scene:
        if self.render.octave_limit is not None and self.volume.kind not in TURBULENT_KINDS:
            raise keyed_error(
                "render.octave_limit",
                self.render.octave_limit,
                f"volume.kind = {self.volume.kind!r} has no turbulence to limit (only "
                + " and ".join(TURBULENT_KINDS)
                + " have)",
            )
        return self

    @model_validator(mode="after")
    def _check_majorant_steps(self) -> Scene:
        if self.render.step_mode != "majorant":
            return self
        volume = self.volume
        if not isinstance(volume, TextureVolume):
            raise keyed_error(
                "render.step_mode",
                "majorant",
                f"sizes steps by a texture's max grid; volume.kind = {volume.kind!r} has none",
            )
        if not volume.empty_space_skipping:
            raise keyed_error(
                "render.step_mode",
                "majorant",
                "reads the texture's max grid: set volume.empty_space_skipping = true",
            )
        if self.render.compositing == "classic":
            raise keyed_error(
                "render.step_mode",
                "majorant",
                'not with render.compositing = "classic", which marches back to front',
            )
        if volume.ramp is not None:
            opacity = [stop[4] for stop in volume.ramp]  # the stops' values increase
            if any(b < a for a, b in zip(opacity, opacity[1:], strict=False)):
                raise keyed_error(
                    "render.step_mode",
                    "majorant",
                    "the ramp's opacity falls somewhere as the value rises, so a cell's largest "
                    "value does not bound its extinction",
                )
        return self

    @model_validator(mode="after")
    def _check_texture_features(self) -> Scene:
        volume = self.volume
        if not isinstance(volume, TextureVolume):
            return self
        if volume.gradients and self.lighting is None:
            raise keyed_error(
                "volume.gradients", True, "shades the light: it needs a [lighting] table"
            )
        if volume.empty_space_skipping:
            if self.render.compositing == "classic":
                raise keyed_error(
                    "volume.empty_space_skipping",
                    True,
                    'not with render.compositing = "classic", which marches back to front',
                )
            if self.render.technique == "slices":
                raise keyed_error(
                    "volume.empty_space_skipping",
                    True,
                    'not with render.technique = "slices", which draws every slice',
                )
            # A value of 0 reads the baked ramp's first entry (the filter clamps to it below
            # its centre), so the ramp must be transparent there, wherever its first stop is.
            first = bake_gradient(volume.ramp)[0, 3] if volume.ramp is not None else 0.0
            if first > 0.0:
                raise keyed_error(
                    "volume.empty_space_skipping",
                    True,
                    f"the ramp is not transparent at value 0 (a value of 0 reads its first "
                    f"entry, the ramp at {0.5 / LUT_SIZE:g}: alpha {first:.3g}), so empty cells "
                    f"are not empty; make the ramp transparent up to {1 / LUT_SIZE:g}",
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
            raise keyed_error(
                "geometry.background_image",
                str(geometry.background_image),
                f'not with render.technique = "{technique}", {why}',
            )
        size = (self.image.width, self.image.height)
        for key in ("depth_image", "background_image"):
            path = getattr(geometry, key)
            found = None if path is None else _image_size(path)
            if found is not None and found != size:
                raise keyed_error(
                    f"geometry.{key}",
                    str(path),
                    f"is {found[0]}x{found[1]}, the image is {size[0]}x{size[1]}",
                )
        return self
