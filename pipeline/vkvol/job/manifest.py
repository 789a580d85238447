"""What the runner writes back: `DIR/manifest.json` and the JSON-lines events on its stdout, the
one definition the pipeline reads them through. Their JSON Schemas are generated into
`docs/schema/` (a test fails when they are stale), and every test render's manifest and events
are validated against these models, which allow no unknown key and have no defaults."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, TypeAdapter

from .model import Contract

__all__ = [
    "CompiledEvent",
    "Device",
    "DoneEvent",
    "Event",
    "FailedEvent",
    "FailedImage",
    "ImageEntry",
    "ImageEvent",
    "ImageTimes",
    "Manifest",
    "PipelineEntry",
    "StartEvent",
    "Validation",
    "parse_event",
    "read_manifest",
]

Technique = Literal["compute", "fragment", "slices"]


class Device(Contract):
    index: int = Field(ge=0, description="the device's index among the Vulkan devices")
    name: str = Field(description='e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"')
    type: Literal["cpu", "discrete-gpu", "integrated-gpu", "virtual-gpu", "other"]
    driver_name: str = Field(description='e.g. "llvmpipe", "NVIDIA"')
    driver_info: str = Field(description="the driver's version text")
    api_version: str = Field(description="the device's Vulkan version, e.g. 1.3.230")
    vendor_id: int = Field(ge=0, description="PCI vendor id")
    device_id: int = Field(ge=0, description="PCI device id")


class Validation(Contract):
    enabled: bool = Field(description="whether the Khronos validation layer was on")
    messages: int = Field(ge=0, description="how many messages it printed")


class PipelineEntry(Contract):
    shader: str = Field(description="the hash of the permutation's SPIR-V")
    technique: Technique = Field(description="compute, fragment or slices")
    images: int = Field(ge=1, description="how many of the job's images use it")
    compile_ms: float = Field(ge=0.0, description="compiling, validating and reflecting it")
    cached: bool = Field(description="whether every stage came from the SPIR-V cache")
    spirv_bytes: int = Field(ge=0, description="the size of its stages' SPIR-V together")
    instructions: int = Field(ge=0, description="its stages' SPIR-V instructions together")


class ImageTimes(Contract):
    """An image the runner wrote: its files, size, times and samples."""

    name: str = Field(description="the job image's name")
    index: int = Field(ge=0, description="the image's position in the job")
    exr: str = Field(description="the EXR, relative to DIR")
    png: str = Field(description="the PNG preview, relative to DIR")
    width: int = Field(ge=1, description="pixels across")
    height: int = Field(ge=1, description="pixels down")
    gpu_ms: float = Field(ge=0.0, description="GPU timestamps around the dispatch or draws")
    gpu_ms_runs: list[float] = Field(min_length=1, description="every timed run's GPU time")
    cpu_ms: float = Field(ge=0.0, description="wall time from recording to the image read back")
    samples: int = Field(ge=0, description="volume-function evaluations")
    samples_per_second: float = Field(ge=0.0)
    invalid_samples: int = Field(
        ge=0, description="samples whose extinction was NaN, infinite or negative (taken as 0)"
    )
    nonfinite_pixels: int = Field(ge=0, description="pixels with a NaN or infinite channel")
    capped_rays: int = Field(
        ge=0,
        description="rays that reached `render.steps` samples before the end of their chord (a "
        "step length), or with medium left on it or with steps deeper than `optical_step` "
        "(majorant steps): the image is not what those steps ask for",
    )

    def not_finite(self) -> str:
        """What is not as the shader's steps ask about the image, for a warning (pixels that are
        not finite, samples refused, rays capped); empty when nothing is."""
        found = []
        if self.nonfinite_pixels:
            found.append(f"{self.nonfinite_pixels} pixel(s) NaN or infinite")
        if self.invalid_samples:
            found.append(
                f"{self.invalid_samples} sample(s) with NaN, infinite or negative extinction "
                "(taken as no medium)"
            )
        if self.capped_rays:
            found.append(
                f"{self.capped_rays} ray(s) reached render.steps with part of their chord "
                "unsampled or undersampled (raise render.steps)"
            )
        return "; ".join(found)

    shader_hash: str = Field(description="the hash of the permutation's SPIR-V")
    technique: Technique = Field(description="how the image was drawn")


class ImageEntry(ImageTimes):
    defines: dict[str, str] = Field(description="the permutation's preprocessor definitions")
    metadata: dict[str, Any] = Field(description="the job image's `metadata`, as it was")


class FailedImage(Contract):
    """An image that failed alone, the job's other images rendered: the driver would cut, or
    did cut, its shader's loops short, so it is not written."""

    name: str = Field(description="the job image's name")
    index: int = Field(ge=0, description="the image's position in the job")
    kind: Literal["cut"] = Field(description="why: its loops were (or would be) cut short")
    message: str = Field(description="the runner's message, naming the image and what to lower")


class Manifest(Contract):
    version: Literal[1] = Field(description="the manifest format's version")
    runner: str = Field(description='"vkvol-runner VERSION"')
    device: Device
    validation: Validation
    wall_ms: float = Field(ge=0.0, description="the whole run's wall time")
    repeat: int = Field(ge=1, description="timed renders per image (the medians are reported)")
    warm_up: bool = Field(description="whether each image was rendered once untimed first")
    pipelines: list[PipelineEntry]
    images: list[ImageEntry]
    failed: list[FailedImage] = Field(description="the images that failed alone, in job order")


class CompiledEvent(Contract):
    event: Literal["compiled"]
    shader: str
    technique: Technique
    source: str | list[str]
    defines: dict[str, str]
    cached: bool
    ms: float = Field(ge=0.0)


class StartEvent(Contract):
    event: Literal["start"]
    images: int = Field(ge=1)
    device: str
    driver: str


class ImageEvent(ImageTimes):
    event: Literal["image"]
    images: int = Field(ge=1, description="how many images the job has")


class FailedEvent(FailedImage):
    event: Literal["failed"]
    images: int = Field(ge=1, description="how many images the job has")


class DoneEvent(Contract):
    event: Literal["done"]
    manifest: str = Field(
        description="the manifest's path, DIR/manifest.json as the runner was given DIR "
        "(relative when DIR is)"
    )
    validation_messages: int = Field(ge=0)
    wall_ms: float = Field(ge=0.0, description="the whole run's wall time, as in the manifest")


Event = Annotated[
    CompiledEvent | StartEvent | ImageEvent | FailedEvent | DoneEvent,
    Field(discriminator="event"),
]
_EVENT = TypeAdapter(Event)


def parse_event(value: Any) -> CompiledEvent | StartEvent | ImageEvent | FailedEvent | DoneEvent:
    """One stdout line's object as its event model (pydantic.ValidationError when it is not)."""
    return _EVENT.validate_python(value)


def read_manifest(out_dir: Path) -> dict[str, Any]:
    """`out_dir/manifest.json` checked against the model, as plain JSON (for tools that add to
    it); raises pydantic.ValidationError naming what drifted."""
    text = (out_dir / "manifest.json").read_bytes()
    return Manifest.model_validate_json(text).model_dump(mode="json")
