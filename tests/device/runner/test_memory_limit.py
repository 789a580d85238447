"""`run_render` under a memory limit (RLIMIT_DATA, through prlimit) on lavapipe: a generous
limit changes no pixel and leaves this process's own limit alone; a render larger than its limit
raises RunnerOutOfMemory naming the limit, within a second or so; a limit too small for the
runner to start is named too, however the runner dies of it (a crash that says nothing, a
refused thread, a Vulkan set-up failure); and a failure that is not memory's stays a plain
RunnerError."""

from __future__ import annotations

import os
import re
import resource
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.images import outputs_in, read_exr
from support.jobs import job_dict
from support.paths import SCENES
from support.runner import write_job_file
from vkvol.runner import RunnerError, RunnerOutOfMemory, run_render
from vkvol.scene import load_scene

MIB = 2**20
# llvmpipe's thread count, pinned where a limit is near what the runner needs: each thread's
# stack counts against RLIMIT_DATA (about 16 MiB each), so the baseline follows the cores.
TWO_THREADS = {"LP_NUM_THREADS": "2"}
# Far above a small render on any machine (about 210 MiB of VmData with two threads, plus
# 16 MiB per thread).
GENEROUS = 4096 * MIB


def box_job(folder: Path, size: int) -> Path:
    sets = [f"image.width={size}", f"image.height={size}"]
    scene = load_scene(SCENES / "homogeneous-box.toml", sets)
    return write_job_file(job_dict(scene, "box", folder), folder)


def render(job: Path, out: Path, runner: Path, **options: Any) -> Path:
    """The EXR of the job's one image, rendered by `run_render` with `options`."""
    done = run_render(job, out, runner=runner, progress=False, **options)
    return out / done.manifest.images[0].exr


def test_a_generous_limit_changes_nothing(runner: Path, tmp_path: Path) -> None:
    job = box_job(tmp_path / "job", 64)
    own_limit = resource.getrlimit(resource.RLIMIT_DATA)
    free = read_exr(render(job, tmp_path / "free", runner))
    limited = read_exr(render(job, tmp_path / "limited", runner, memory_limit=GENEROUS))
    np.testing.assert_array_equal(limited, free)
    assert resource.getrlimit(resource.RLIMIT_DATA) == own_limit


def test_a_render_larger_than_its_limit_names_the_limit(runner: Path, tmp_path: Path) -> None:
    """A 4096 x 4096 image needs a 256 MiB storage image alone, past a limit of 320 MiB: about
    110 MiB above the runner's own (two threads). vkAllocateMemory is refused at once."""
    job = box_job(tmp_path / "job", 4096)
    started = time.monotonic()
    with pytest.raises(RunnerOutOfMemory, match="went over its memory limit of 320 MiB") as error:
        render(job, tmp_path / "out", runner, memory_limit=320 * MIB, env=TWO_THREADS)
    assert time.monotonic() - started < 10
    assert error.value.limit == 320 * MIB and error.value.exit_code != 0
    assert outputs_in(tmp_path / "out") == []


@pytest.mark.parametrize("limit_mib", [48, 64, 80])
def test_a_limit_too_small_to_start_is_named(runner: Path, tmp_path: Path, limit_mib: int) -> None:
    """Seen with two threads: at 48 MiB a thread cannot be made (SIGABRT), at 80 a SIGSEGV with
    nothing said. The runner maps no OpenImageIO since its formats moved into modules, and this
    render starts within 104 MiB (it used to need more than 128), so the limits stay well below
    that. Some limits near the runner's own hang a render until --timeout: 5 s here."""
    job = box_job(tmp_path / "job", 64)
    with pytest.raises(RunnerOutOfMemory, match=f"memory limit of {limit_mib} MiB"):
        render(job, tmp_path / "out", runner, memory_limit=limit_mib * MIB, env=TWO_THREADS,
               timeout=5.0, kill_after=30.0)  # fmt: skip


def test_a_failure_that_is_not_memory_stays_a_runner_error(runner: Path, tmp_path: Path) -> None:
    job = tmp_path / "job.json"
    job.write_text("{}", encoding="utf-8")
    with pytest.raises(RunnerError) as error:
        render(job, tmp_path / "out", runner, memory_limit=GENEROUS)
    assert not isinstance(error.value, RunnerOutOfMemory), error.value
    assert error.value.exit_code == 2  # bad input


def test_a_limit_must_be_positive(runner: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="positive number of bytes"):
        render(box_job(tmp_path / "job", 8), tmp_path / "out", runner, memory_limit=0)


def test_a_crash_tells_its_memory_at_the_moment_it_crashed(runner: Path, tmp_path: Path) -> None:
    """Under a 48 MiB limit the runner dies by a signal before it renders; its crash handler
    says by how much it was at the limit (its VmData then, and the limit), and the signal still
    ends it."""
    job = box_job(tmp_path / "job", 64)
    limit = 48 * MIB
    done = subprocess.run(
        ["prlimit", f"--data={limit}", "--", str(runner), "render", str(job), "--out",
         str(tmp_path / "out")],
        capture_output=True, text=True, timeout=60, env={**os.environ, **TWO_THREADS},
    )  # fmt: skip
    assert done.returncode < 0, done.stderr  # ended by the signal, as without the handler
    crashed = re.search(r"crashed by signal (\d+) with VmData (\d+) kB of a data limit of (\d+) kB",
                        done.stderr)  # fmt: skip
    assert crashed, done.stderr
    assert int(crashed.group(1)) == -done.returncode
    assert int(crashed.group(3)) == limit // 1024
    assert limit // 1024 - 32 * 1024 <= int(crashed.group(2)) <= limit // 1024
