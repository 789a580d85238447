"""Planning a sweep: each point's job, its content key and image name, and its plot series."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..job.build import ASSETS_DIR, build_job
from ..paths import repo_root
from .config import SweepConfig
from .expand import SweepPoint
from .keys import Digests, canonical, file_digests, portable, sha256
from .merge import SHARED_TABLES

__all__ = ["Planned", "plan", "series"]

# Features of a module, as a plot series names them (vkvol.job.shader_defines).
SERIES_FEATURES: dict[str, str] = {
    "VKVOL_STEP_BY_LENGTH": "length-steps",
    "VKVOL_FEATURE_JITTER": "jitter",
    "VKVOL_FEATURE_EARLY_EXIT": "early-exit",
    "VKVOL_FEATURE_EMPTY_SPACE_SKIP": "skipping",
    "VKVOL_FEATURE_LIGHTING": "lit",
    "VKVOL_FEATURE_SHADOWS": "shadows",
    "VKVOL_FEATURE_GRADIENTS": "gradients",
    "VKVOL_COMPOSITING_CLASSIC": "classic",
    "VKVOL_CLASSIC_FP16": "fp16",
}


def series(image: dict[str, Any]) -> str:
    defines = image["shader"].get("defines", {})
    features = [name for define, name in SERIES_FEATURES.items() if define in defines]
    return "+".join([image.get("technique", "compute"), *features])


@dataclass
class Planned:
    point: SweepPoint
    key: str
    name: str
    job: dict[str, Any]  # the point's own job (one image, named `name`)


def plan(
    points: Sequence[SweepPoint],
    config: SweepConfig,
    runner: Path,
    digests: Digests,
    device: str,
) -> list[Planned]:
    shaders = digests.tree(repo_root() / "shaders")
    version = digests.file(runner)  # the binary: a rebuilt runner may render or time otherwise
    planned = []
    for point in points:
        job = build_job(
            point.scene,
            "point",
            origin=str(config.scene_path),
            runner=runner,
            assets_dir=config.out / ASSETS_DIR,
        )
        image = job["images"][0]
        content = {
            "image": portable(
                {k: v for k, v in image.items() if k not in ("name", "params")}, config.out
            ),
            "tables": portable({t: job.get(t, {}) for t in SHARED_TABLES}, config.out),
            "files": file_digests(job, digests),
            "shaders": shaders,
            "runner": version,
            "device": device,
            "repeat": config.repeat,
            "warm_up": config.warm_up,
        }
        key = sha256(canonical(content))
        name = f"p{point.index:04d}-{key[:8]}"
        image["name"] = name
        image["params"] = {
            "sweep": {"point": point.index, "values": point.values},
            **image["params"],
        }
        planned.append(Planned(point, key, name, job))
    return planned
