"""The runner's SPIR-V and pipeline caches on disk, keyed by content: the preprocessed source
(includes resolved), the defines, the stage and the tool versions for modules; device and driver
for pipelines. A hit changes nothing in the output; an edited include misses; --no-cache reads and
writes nothing."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from support.jobs import image_spec, job_of, kind_id
from support.paths import SHADERS
from support.runner import Render, render_job
from vkvol.job.manifest import CompiledEvent


def fireball_job(shaders: Path, kind: str = "fireball") -> dict[str, Any]:
    ramp = [[1.0, 0.5, 0.1, 1.0], [0.0, 0.0, 0.0, 0.0]]
    image = image_spec(
        "fireball",
        kind=kind_id(kind),
        shaders=shaders,
        width=32,
        height=32,
        volume={"bounds_min": [-1, -1, -1], "bounds_max": [1, 1, 1], "density": 4,
                "lut": "gradient"},
        render={"steps": 32},
    )  # fmt: skip
    return job_of(image, luts={"gradient": ramp})


def compiled(render: Render) -> list[CompiledEvent]:
    return [event for event in render.events if isinstance(event, CompiledEvent)]


def test_a_second_run_hits_the_caches_and_changes_nothing(runner: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    job = fireball_job(SHADERS)
    first = render_job(job, tmp_path / "first", "--cache-dir", str(cache), runner=runner)
    second = render_job(job, tmp_path / "second", "--cache-dir", str(cache), runner=runner)
    assert [e.cached for e in compiled(first)] == [False]
    assert [e.cached for e in compiled(second)] == [True]
    assert [p.cached for p in second.manifest.pipelines] == [True]
    assert compiled(first)[0].shader == compiled(second)[0].shader
    assert first.path("exr").read_bytes() == second.path("exr").read_bytes()
    assert len(list((cache / "spirv").glob("*.spv"))) == 1
    assert len(list((cache / "pipelines").glob("*.bin"))) == 1
    # Another permutation is another entry.
    render_job(fireball_job(SHADERS, "homogeneous-box"), tmp_path / "box", "--cache-dir",
               str(cache), runner=runner)  # fmt: skip
    assert len(list((cache / "spirv").glob("*.spv"))) == 2


def test_an_edited_include_misses_the_cache(runner: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    shaders = tmp_path / "shaders"
    shutil.copytree(SHADERS, shaders)
    render_job(fireball_job(shaders), tmp_path / "before", "--cache-dir", str(cache), runner=runner)
    noise = shaders / "include" / "noise.glsl"
    text = noise.read_text()
    assert "return sum;" in text
    noise.write_text(text.replace("return sum;", "return 0.5 * sum;"))
    after = render_job(
        fireball_job(shaders), tmp_path / "after", "--cache-dir", str(cache), runner=runner
    )
    assert [e.cached for e in compiled(after)] == [False]
    assert len(list((cache / "spirv").glob("*.spv"))) == 2


def test_no_cache_reads_and_writes_nothing(runner: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    plain = render_job(
        fireball_job(SHADERS), tmp_path / "plain", "--cache-dir", str(cache), "--no-cache",
        runner=runner,
    )  # fmt: skip
    assert [e.cached for e in compiled(plain)] == [False]
    assert not cache.exists()


def test_another_runner_build_does_not_reuse_a_module(runner: Path, tmp_path: Path) -> None:
    """A module cached by another build of the runner (which may check a source differently or
    emit other SPIR-V) is compiled again; here the other build is a copy made later."""
    cache = tmp_path / "cache"
    job = fireball_job(SHADERS)
    render_job(job, tmp_path / "first", "--cache-dir", str(cache), runner=runner)
    rebuilt = tmp_path / "rebuilt" / runner.name
    rebuilt.parent.mkdir()
    shutil.copy(runner, rebuilt)  # another modification time, as a rebuild has
    other = render_job(job, tmp_path / "other", "--cache-dir", str(cache), runner=rebuilt)
    assert [e.cached for e in compiled(other)] == [False]
    again = render_job(job, tmp_path / "again", "--cache-dir", str(cache), runner=rebuilt)
    assert [e.cached for e in compiled(again)] == [True]
