"""Test cases for a studio's own shaders, in the spirit of OpenImageIO's testsuite: a folder
with a `case.toml` and its golden references in `ref/`.

    scene = "scene.toml"              # the scene, relative to this folder (its GLSL with it)
    set = ["image.width=96"]          # --set overrides, optional
    description = "what it guards"    # optional, shown in the reports

    [sweep]                           # optional: render these points, each with its golden
    params = { "render.steps" = [32, 128] }
    zip = false

    [tolerance]                       # each optional; the defaults are DEFAULT_TOLERANCE's
    mean_flip = 0.005                 # mean HDR-FLIP over the image
    pixel_flip = 0.1                  # a pixel whose FLIP passes this counts as over ...
    over_share = 0.002                # ... and at most this share of pixels may be over
    max_abs = 0.25                    # the largest |render - reference| on linear rgb
    nonfinite = 0                     # NaN or infinite pixels allowed

    [budget]                          # optional: the largest pipeline's SPIR-V
    spirv_bytes = 80000
    instructions = 20000

Each image of the case (the scene's, or one per sweep point) is compared with
`ref/NAME.DRIVER.exr` (`lavapipe`, `nvidia`, ...: the device's driver) when there is one, else
with `ref/NAME.exr`."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator

from ..scene import Scene, SceneError, load_scene
from ..sweep.expand import expand, sweep_size
from ..sweep.params import table_params
from .config import read_model
from .discover import DiscoverError

__all__ = [
    "CASE_NAME",
    "DEFAULT_TOLERANCE",
    "MAX_CASE_IMAGES",
    "MAX_CASES",
    "Budget",
    "Case",
    "CaseFile",
    "CaseImage",
    "Tolerance",
    "case_folders",
    "driver_key",
    "load_case",
    "reference_for",
]

CASE_NAME = "case.toml"
REF_DIR = "ref"
# The most images one case renders, and the most cases one validation takes: bounds that name
# themselves (a case is a regression check, not a sweep).
MAX_CASE_IMAGES = 64
MAX_CASES = 1000


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Tolerance(_Strict):
    """How far a render may be from its golden reference (HDR-FLIP on linear rgb)."""

    mean_flip: float = Field(default=0.005, ge=0.0, le=1.0)
    pixel_flip: float = Field(default=0.1, ge=0.0, le=1.0)
    over_share: float = Field(default=0.002, ge=0.0, le=1.0)
    max_abs: float = Field(default=0.25, ge=0.0)
    nonfinite: int = Field(default=0, ge=0)


DEFAULT_TOLERANCE = Tolerance()


class Budget(_Strict):
    """The most SPIR-V any one pipeline of the case may take (its stages together)."""

    spirv_bytes: int | None = Field(default=None, ge=1)
    instructions: int | None = Field(default=None, ge=1)


class CaseSweep(_Strict):
    params: dict[str, list[str | int | float | bool | list[float]] | str] = Field(min_length=1)
    zip: bool = False


class CaseFile(_Strict):
    scene: str
    set: list[str] = Field(default_factory=list)
    description: str = ""
    sweep: CaseSweep | None = None
    tolerance: Tolerance = Field(default_factory=Tolerance)
    budget: Budget = Field(default_factory=Budget)

    @field_validator("scene")
    @classmethod
    def _relative(cls, value: str) -> str:
        if Path(value).is_absolute():
            raise ValueError("must be relative to the case's folder")
        return value


@dataclass
class CaseImage:
    name: str  # the image's name: the reference's NAME
    scene: Scene
    values: dict[str, object]  # the sweep point's values (empty without a sweep)


@dataclass
class Case:
    folder: Path
    config: CaseFile
    scene_path: Path
    images: list[CaseImage]

    @property
    def name(self) -> str:
        return self.folder.name

    @property
    def file(self) -> Path:
        return self.folder / CASE_NAME

    @property
    def ref_dir(self) -> Path:
        return self.folder / REF_DIR


def case_folders(paths: Iterable[Path], max_cases: int = MAX_CASES) -> list[Path]:
    """The folders holding a `case.toml` among `paths` (a folder itself, or below it; hidden
    folders left out), sorted."""
    found: set[Path] = set()
    for path in paths:
        if not path.is_dir():
            continue
        for case in path.glob(f"**/{CASE_NAME}"):
            if any(part.startswith(".") for part in case.relative_to(path).parts):
                continue
            found.add(case.parent)
            if len(found) > max_cases:
                raise DiscoverError(
                    f"{path}: more than {max_cases} test cases (MAX_CASES); validate the tree "
                    "in parts"
                )
    return sorted(found)


def _point_name(stem: str, values: dict[str, object]) -> str:
    """`stem.steps-32.density-2`: the last part of each key with its value, in a file name's
    letters (an image name may use only letters, digits, '.', '_' and '-')."""
    parts = [stem]
    for key, value in values.items():
        text = "_".join(str(v) for v in value) if isinstance(value, list) else str(value)
        parts.append(re.sub(r"[^A-Za-z0-9_-]", "_", f"{key.rpartition('.')[2]}-{text}"))
    return ".".join(parts)


def load_case(folder: Path) -> Case:
    """The case in `folder`, every image's scene checked: DiscoverError naming the file and key
    when the case or its scene is wrong."""
    path = folder / CASE_NAME
    config = read_model(path, CaseFile)
    scene_path = folder / config.scene
    if not scene_path.is_file():
        raise DiscoverError(f"{path}: scene: {scene_path} is not a file")
    stem = scene_path.stem
    try:
        if config.sweep is None:
            images = [CaseImage(stem, load_scene(scene_path, config.set), {})]
        else:
            params = table_params(config.sweep.params, f"{path}: sweep.params")
            count = sweep_size(params, config.sweep.zip)
            if count > MAX_CASE_IMAGES:
                raise DiscoverError(
                    f"{path}: sweep makes {count} images, over the limit of {MAX_CASE_IMAGES} "
                    "per case (MAX_CASE_IMAGES); split it into several cases"
                )
            points = expand(
                scene_path, params, config.sweep.zip, config.set, max_points=MAX_CASE_IMAGES
            )
            images = [CaseImage(_point_name(stem, p.values), p.scene, p.values) for p in points]
    except SceneError as error:
        raise DiscoverError("\n".join(f"{path}: {p}" for p in error.problems)) from None
    names = [image.name for image in images]
    if len(set(names)) != len(names):
        raise DiscoverError(f"{path}: two sweep points make one image name; sweep fewer values")
    return Case(folder=folder, config=config, scene_path=scene_path, images=images)


def driver_key(driver_name: str) -> str:
    """The reference variant a device's driver reads: `lavapipe` for Mesa's llvmpipe, else the
    driver's name in lower case (`nvidia`, `radv`, ...)."""
    name = driver_name.strip().lower()
    if name == "llvmpipe":
        return "lavapipe"
    return re.sub(r"[^a-z0-9]+", "-", name).strip("-") or "unknown"


def reference_for(case: Case, name: str, driver: str) -> Path | None:
    """`ref/NAME.DRIVER.exr` when there is one, else `ref/NAME.exr`, else None."""
    for candidate in (case.ref_dir / f"{name}.{driver}.exr", case.ref_dir / f"{name}.exr"):
        if candidate.is_file():
            return candidate
    return None


def finite_or_none(value: float) -> float | None:
    """A figure for JSON: NaN and infinities (none measured) as None."""
    return value if math.isfinite(value) else None
