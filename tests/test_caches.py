"""SPIR-V and pipeline caches on disk, keyed by content: the preprocessed source (includes
resolved), the defines, the stage and the tool versions for modules; device and driver for
pipelines. A hit changes nothing in the output; an edited include misses."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

from support import REPO_ROOT


def job(shaders: Path, kind: str = "2") -> dict[str, Any]:
    ramp = [[1.0, 0.5, 0.1, 1.0], [0.0, 0.0, 0.0, 0.0]]
    return {
        "version": 2,
        "luts": {"gradient": ramp},
        "images": [
            {
                "name": "fireball",
                "shader": {
                    "source": str(shaders / "techniques" / "march.comp.glsl"),
                    "include_dirs": [str(shaders / "include"), str(shaders)],
                    "defines": {"VKVOL_VOLUME_KIND": kind},
                },
                "width": 32,
                "height": 32,
                "camera": {"eye": [0, 0, 3.5], "target": [0, 0, 0], "fov_y_deg": 40},
                "volume": {
                    "bounds_min": [-1, -1, -1],
                    "bounds_max": [1, 1, 1],
                    "density": 4,
                    "lut": "gradient",
                },
                "render": {"steps": 32},
            }
        ],
    }


def render(runner: Path, tmp_path: Path, name: str, spec: dict[str, Any], *args: str) -> list[Any]:
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(spec))
    done = subprocess.run(
        [str(runner), "render", str(path), "--out", str(tmp_path / name), "--validation", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    events = [json.loads(line) for line in done.stdout.splitlines()]
    return [e for e in events if e["event"] == "compiled"]


def test_a_second_run_hits_the_caches_and_changes_nothing(runner: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    spec = job(REPO_ROOT / "shaders")
    first = render(runner, tmp_path, "first", spec, "--cache-dir", str(cache))
    second = render(runner, tmp_path, "second", spec, "--cache-dir", str(cache))
    assert [e["cached"] for e in first] == [False]
    assert [e["cached"] for e in second] == [True]
    assert first[0]["shader"] == second[0]["shader"]
    assert (tmp_path / "first" / "fireball.exr").read_bytes() == (
        tmp_path / "second" / "fireball.exr"
    ).read_bytes()
    assert len(list((cache / "spirv").glob("*.spv"))) == 1
    assert len(list((cache / "pipelines").glob("*.bin"))) == 1
    # Another permutation is another entry.
    render(runner, tmp_path, "box", job(REPO_ROOT / "shaders", kind="1"), "--cache-dir", str(cache))
    assert len(list((cache / "spirv").glob("*.spv"))) == 2


def test_an_edited_include_misses_the_cache(runner: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO_ROOT / "shaders", shaders)
    render(runner, tmp_path, "before", job(shaders), "--cache-dir", str(cache))
    noise = shaders / "include" / "noise.glsl"
    noise.write_text(noise.read_text().replace("return sum;", "return 0.5 * sum;"))
    after = render(runner, tmp_path, "after", job(shaders), "--cache-dir", str(cache))
    assert [e["cached"] for e in after] == [False]
    assert len(list((cache / "spirv").glob("*.spv"))) == 2


def test_no_cache_reads_and_writes_nothing(runner: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    spec = job(REPO_ROOT / "shaders")
    events = render(runner, tmp_path, "plain", spec, "--cache-dir", str(cache), "--no-cache")
    assert [e["cached"] for e in events] == [False]
    assert not cache.exists()
