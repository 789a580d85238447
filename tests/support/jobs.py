"""Jobs for the tests: those the device tests write by hand (docs/job-format.md, version 2, the
built-in shaders named by absolute path), and the JSON of the jobs the pipeline builds."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Any

from vkvol.job.build import build_job, job_json
from vkvol.job.stage import Stager
from vkvol.scene import parse_scene

from .paths import SHADERS

# The shader files of each technique, as docs/job-format.md names them.
TECHNIQUE_FILES: dict[str, tuple[str, ...]] = {
    "compute": ("march.comp.glsl",),
    "fragment": ("box_proxy.vert.glsl", "box_proxy.frag.glsl"),
    "slices": ("slices.vert.glsl", "slices.frag.glsl"),
}

# The volume keys every job the pipeline writes carries, at their defaults (docs/job-format.md).
VOLUME_DEFAULTS: dict[str, Any] = {
    "color": [1.0, 1.0, 1.0], "noise_freq": 2.0, "noise_amp": 0.5, "distance_scale": 1.0,
    "octaves": 4, "time": 0.0, "time_scale": [0.0, 0.0, 0.0], "width": 0.4, "params": [],
}  # fmt: skip

# How the stager names what it copies into a job's folder (vkvol.job.stage).
STAGED_FILE = re.compile(r"inputs/[0-9a-f]{16}/[^/]+")
STAGED_SHADERS = re.compile(r"inputs/shaders-[0-9a-f]{16}")
STAGED_USER = re.compile(r"inputs/user-[0-9a-f]{16}")


def shader_source(technique: str = "compute", shaders: Path = SHADERS) -> str | list[str]:
    files = [str(shaders / "techniques" / name) for name in TECHNIQUE_FILES[technique]]
    return files[0] if len(files) == 1 else files


def image_spec(
    name: str,
    *,
    kind: int = 1,
    technique: str = "compute",
    defines: dict[str, str] | None = None,
    shaders: Path = SHADERS,
    width: int = 32,
    height: int = 24,
    camera: dict[str, Any] | None = None,
    volume: dict[str, Any] | None = None,
    render: dict[str, Any] | None = None,
    **keys: Any,
) -> dict[str, Any]:
    """One job image of the built-in marcher (or a raster technique) over volume kind `kind`:
    a unit box seen from the front unless `camera` and `volume` say otherwise."""
    return {
        "name": name,
        "technique": technique,
        "shader": {
            "source": shader_source(technique, shaders),
            "include_dirs": [str(shaders / "include"), str(shaders)],
            "defines": {"VKVOL_VOLUME_KIND": str(kind), **(defines or {})},
        },
        "width": width,
        "height": height,
        "camera": camera or {"eye": [0.0, 0.0, 3.5], "target": [0.0, 0.0, 0.0], "fov_y_deg": 40},
        "volume": volume or {"bounds_min": [-1, -1, -1], "bounds_max": [1, 1, 1], "density": 1.0},
        "render": render or {"steps": 16, "mode": "absorption"},
        **keys,
    }


def job_of(*images: dict[str, Any], **tables: Any) -> dict[str, Any]:
    """A version-2 job of these images and tables (`luts`, `textures`, `pictures`)."""
    return {"version": 2, **tables, "images": list(images)}


def job_dict(scene: Any, name: str, job_dir: Path, **options: Any) -> dict[str, Any]:
    """The JSON of the job `build_job` makes for a scene, its files staged into job_dir."""
    return job_json(build_job(scene, name, Stager(job_dir), **options))


def staged_shader_tree(shader: dict[str, Any]) -> str:
    """The staged shader tree (inputs/shaders-HASH) a built job's shader names, checked to be
    one and to be named as both include folders."""
    tree = shader["include_dirs"][1]
    assert STAGED_SHADERS.fullmatch(tree), tree
    assert shader["include_dirs"] == [f"{tree}/include", tree], shader
    return tree


def kind_id(kind: str) -> int:
    """A volume kind's VKVOL_VOLUME_KIND id as shaders/include/vkvol_interface.h defines it,
    read here with a pattern of its own (not through vkvol.interface, which is under test)."""
    name = "VKVOL_VOLUME_" + kind.upper().replace("-", "_")
    header = (SHADERS / "include" / "vkvol_interface.h").read_text(encoding="utf-8")
    (value,) = re.findall(rf"^#define {name} (\d+)\b", header, re.M)
    return int(value)


# The VKVOL_VOLUME_KIND define of each kind, as a job's defines carry it.
BOX, FIREBALL, USER = (str(kind_id(k)) for k in ("homogeneous-box", "fireball", "user"))
TEXTURE, FLAME, EXPLOSION = (str(kind_id(k)) for k in ("texture", "flame", "explosion"))


def image_of(raw: dict[str, Any], *overrides: str) -> dict[str, Any]:
    """The one image of the job built for a raw scene (staged into a folder thrown away)."""
    with tempfile.TemporaryDirectory() as job_dir:
        job = job_dict(parse_scene(raw, "<test>", overrides), "x", Path(job_dir))
    (image,) = job["images"]
    return image


def texture_image(name: str, texture: str, bounds: list[list[float]]) -> dict[str, Any]:
    """A 96 x 96 image of the texture volume `texture` (a `textures` entry) in `bounds`, density
    1.7, in absorption mode with 512 steps, seen from (0.4, 0.9, 3.2) with a 45 degree view."""
    return image_spec(
        name,
        kind=kind_id("texture"),
        width=96,
        height=96,
        camera={"eye": [0.4, 0.9, 3.2], "target": [0, 0, 0], "fov_y_deg": 45.0},
        volume={"bounds_min": bounds[0], "bounds_max": bounds[1], "density": 1.7,
                "texture": texture},
        render={"steps": 512, "mode": "absorption"},
    )  # fmt: skip
