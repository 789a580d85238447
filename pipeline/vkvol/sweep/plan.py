"""Planning a sweep: each point's job (its files staged into the sweep's folder), its content key,
its image name and its plot series."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..job.build import ASSETS_DIR, build_job
from ..job.model import Image, Job
from ..job.precheck import check_fits_before_staging
from ..job.stage import Stager
from .config import SweepConfig
from .expand import SweepPoint
from .keys import canonical, sha256

__all__ = ["SERIES_FEATURES", "Planned", "plan", "series"]

# Features of a module, as a plot series names them (vkvol.job.defines).
SERIES_FEATURES: dict[str, str] = {
    "VKVOL_STEP_BY_LENGTH": "length-steps",
    "VKVOL_STEP_BY_MAJORANT": "majorant-steps",
    "VKVOL_FEATURE_JITTER": "jitter",
    "VKVOL_FEATURE_EARLY_EXIT": "early-exit",
    "VKVOL_FEATURE_EMPTY_SPACE_SKIP": "skipping",
    "VKVOL_FEATURE_LIGHTING": "lit",
    "VKVOL_FEATURE_SHADOWS": "shadows",
    "VKVOL_FEATURE_LIGHT_VOLUME": "light-volume",
    "VKVOL_FEATURE_GRADIENTS": "gradients",
    "VKVOL_COMPOSITING_CLASSIC": "classic",
    "VKVOL_CLASSIC_FP16": "fp16",
}


def series(image: Image) -> str:
    features = [name for define, name in SERIES_FEATURES.items() if define in image.shader.defines]
    return "+".join([image.technique, *features])


@dataclass
class Planned:
    point: SweepPoint
    key: str
    job: Job  # the point's own job (one image, named `name`)

    @property
    def image(self) -> Image:
        return self.job.images[0]

    @property
    def name(self) -> str:
        return self.image.name

    @property
    def series(self) -> str:
        return series(self.image)


def point_key(job: Job, runner_digest: str, device: str, config: SweepConfig) -> str:
    """Everything the point's image depends on: its job (which names every file by content),
    the runner binary (a rebuilt one may render or time otherwise), the device and the repeats."""
    content = {
        "image": job.images[0].model_dump(mode="json", exclude={"name", "metadata"}),
        "tables": job.model_dump(mode="json", include={"luts", "textures", "pictures"}),
        "runner": runner_digest,
        "device": device,
        "repeat": config.repeat,
        "warm_up": config.warm_up,
    }
    return sha256(canonical(content))


def plan(
    points: Sequence[SweepPoint],
    config: SweepConfig,
    runner: Path,
    stager: Stager,
    device: str,
) -> list[Planned]:
    runner_digest = stager.digest(runner)
    planned = []
    checked: set[object] = set()  # the volume files already held to the device
    for point in points:
        volume_file = getattr(point.scene.volume, "file", None)
        if volume_file not in checked:
            checked.add(volume_file)
            check_fits_before_staging(
                point.scene, "point", config.out, device=config.device, runner=runner,
                assets_dir=config.out / ASSETS_DIR,
            )  # fmt: skip
        job = build_job(
            point.scene,
            "point",
            stager,
            origin=str(config.scene_path),
            runner=runner,
            assets_dir=config.out / ASSETS_DIR,
        )
        key = point_key(job, runner_digest, device, config)
        image = job.images[0]
        image.name = f"p{point.index:04d}-{key[:8]}"
        image.metadata = {
            "sweep": {"point": point.index, "values": point.values},
            **image.metadata,
        }
        planned.append(Planned(point, key, job))
    return planned
