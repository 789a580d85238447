"""`vkvol sweep` end to end on lavapipe: one runner process for the whole sweep, one pipeline per
permutation, the scores against the reference, the report files, the resume after an
interruption (and the flipbook of a sweep over time), one sweep per folder, bad sweeps refused
before anything renders, and a user function's include as part of the points' keys."""

from __future__ import annotations

import csv
import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image
from support.images import png_size, read_exr
from support.paths import REPO_ROOT, SCENES
from support.runner import read_manifest, run_cli

BOX = SCENES / "homogeneous-box.toml"
FIREBALL = SCENES / "fireball.toml"


def _manifest(out: Path) -> dict[str, Any]:
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert isinstance(manifest, dict)
    return manifest


def test_a_sweep_builds_each_pipeline_once_and_scores_every_point(
    runner: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    done = run_cli(
        "sweep", BOX, "--out", out, "--validation", "--repeat", "2",
        "--param", "volume.density=0.5:2:4",
        "--param", "render.technique=compute,slices",
        "--set", "image.width=96", "--set", "image.height=72",
        "--set", "render.steps=32", runner=runner,
    )  # fmt: skip
    assert done.returncode == 0, done.describe()
    assert "recommended:" in done.stdout, done.stdout
    manifest = _manifest(out)
    assert manifest["complete"] is True
    assert manifest["points_total"] == 8 and manifest["rendered_this_run"] == 8
    # The density is a push constant: 8 images, two permutations (compute, slices), each
    # compiled and built once for its four images.
    pipelines = sorted((p["technique"], p["images"]) for p in manifest["pipelines"])
    assert pipelines == [("compute", 4), ("slices", 4)], manifest["pipelines"]
    # ... all by one runner process, with the validation layers on and silent.
    points_manifest = read_manifest(out / "points")
    assert len(points_manifest.images) == 8
    assert points_manifest.validation.enabled is True and points_manifest.validation.messages == 0
    assert points_manifest.repeat == 2 and points_manifest.warm_up is True
    assert all(len(image.gpu_ms_runs) == 2 for image in points_manifest.images)

    points = {p["name"]: p for p in manifest["points"]}
    assert len(points) == 8
    for point in points.values():
        image = point["image"]  # the runner's image event
        assert image["gpu_ms"] > 0 and image["cpu_ms"] > 0 and image["samples"] > 0
        assert sorted(image["gpu_ms_runs"])[0] <= image["gpu_ms"] <= max(image["gpu_ms_runs"])
        assert point["exr"] == f"points/{image['exr']}" and point["name"] == image["name"]
        assert np.isfinite(read_exr(out / point["exr"])).all()
    # The closed form of the box: compute is exact to fp32 at any step count; 32 slices are not.
    compute = [p for p in points.values() if p["image"]["technique"] == "compute"]
    slices = [p for p in points.values() if p["image"]["technique"] == "slices"]
    assert max(p["errors"]["max_abs"] for p in compute) < 1e-4, compute
    assert min(p["errors"]["rmse"] for p in slices) > 10 * max(p["errors"]["rmse"] for p in compute)
    # Denser boxes are harder for the slices: their error grows with the density.
    by_density = sorted(slices, key=lambda p: p["values"]["volume.density"])
    assert by_density[0]["errors"]["rmse"] < by_density[-1]["errors"]["rmse"]

    with open(out / "results.csv", newline="", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 8 and {"volume.density", "render.technique", "flip"} <= set(rows[0])
    recommended = [r for r in rows if r["recommended"] == "1"]
    assert len(recommended) == 1 and float(recommended[0]["flip"]) <= 0.01
    assert recommended[0]["name"] == manifest["recommended"]
    for name in ("report.md", "report.html"):
        text = (out / name).read_text(encoding="utf-8")
        assert all(point in text for point in points), name
    for name in ("pareto.png", "contact.png"):
        assert png_size(out / name)[0] > 100
        with Image.open(out / name) as picture:
            picture.verify()
    assert not (out / "flipbook.json").exists()  # no time in this sweep


def _wait_for_records(points: Path, count: int, process: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        records = [p for p in points.glob("p*.json")] if points.is_dir() else []
        if len(records) >= count:
            return
        if process.poll() is not None:
            pytest.fail(f"the sweep ended (exit {process.returncode}) before it was interrupted")
        time.sleep(0.02)
    pytest.fail("no point was rendered in 120 s")


def _interrupted(
    args: list[str], runner: Path, ready: Callable[[subprocess.Popen[str]], None]
) -> tuple[subprocess.Popen[str], str, str]:
    """Run `args`, and Ctrl-C it once `ready(process)` returns; its (process, stdout, stderr)."""
    # Its own process group, so that Ctrl-C (SIGINT to the group) reaches vkvol and its runner.
    env = dict(os.environ, VKVOL_RUNNER=str(runner))
    process = subprocess.Popen(
        args, cwd=REPO_ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        start_new_session=True, env=env,
    )  # fmt: skip
    try:
        ready(process)
        os.killpg(process.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
    return process, stdout, stderr


def test_an_interrupted_sweep_resumes_where_it_stopped(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    args = [
        sys.executable, "-m", "vkvol", "sweep", str(FIREBALL), "--out", str(out),
        "--param", "volume.time=0:2.3:24", "--repeat", "3",
        "--set", "image.width=128", "--set", "image.height=128", "--set", "render.steps=48",
        "--set", 'sweep.reference="converged"', "--set", "sweep.reference_steps=96",
    ]  # fmt: skip
    process, stdout, stderr = _interrupted(
        args, runner, lambda process: _wait_for_records(out / "points", 2, process)
    )
    assert process.returncode == 130, f"{stdout}\n{stderr}"
    assert "run the same command again" in stderr, stderr

    partial = _manifest(out)
    assert partial["complete"] is False
    done = partial["points_done"]
    assert 2 <= done < 24, partial
    # Consistent: every recorded point has its complete image; nothing else is claimed.
    first = {}
    for point in partial["points"]:
        assert read_exr(out / point["exr"]).shape == (128, 128, 4)
        first[point["name"]] = (out / point["exr"]).stat().st_mtime_ns

    records_at_stop = len(list((out / "points").glob("p*.json")))
    assert records_at_stop >= done  # a record may have landed as the runner was stopped
    resumed = run_cli(*args[3:], runner=runner)
    assert resumed.returncode == 0, resumed.describe()
    assert f"{records_at_stop} already rendered, {24 - records_at_stop} to render" in (
        resumed.stdout
    ), resumed.stdout
    final = _manifest(out)
    assert final["complete"] is True and final["points_done"] == 24
    assert final["rendered_this_run"] == 24 - records_at_stop
    points_manifest = read_manifest(out / "points")
    assert len(points_manifest.images) == 24 - records_at_stop  # the second run rendered only those
    for name, mtime in first.items():  # ... and left the first run's images alone
        assert (out / "points" / f"{name}.exr").stat().st_mtime_ns == mtime
    assert not [p for p in (out / "points").iterdir() if ".tmp" in p.name]

    # A sweep over time is also a flipbook: 24 frames, 5 x 5, in time order.
    layout = json.loads((out / "flipbook.json").read_text())
    assert (layout["rows"], layout["columns"], len(layout["frames"])) == (5, 5, 24)
    times = [frame["time"] for frame in layout["frames"]]
    assert times == sorted(times) and times[0] == 0.0 and times[-1] == pytest.approx(2.3)
    atlas = read_exr(out / "flipbook.exr")
    assert atlas.shape == (5 * 128, 5 * 128, 4)
    frame = layout["frames"][7]
    name = frame["name"]
    x, y = frame["x"], frame["y"]
    np.testing.assert_array_equal(
        atlas[y : y + 128, x : x + 128], read_exr(out / "points" / f"{name}.exr")
    )

    # A killed run's reference work folder goes; "llvmpipe" names the device the default chose,
    # so nothing renders again; the manifest still lists the pipeline that made the points.
    (out / ".references-killed").mkdir()
    (out / ".references-killed" / "job.json").write_text("{}")
    again = run_cli(*args[3:], "--device", "llvmpipe", runner=runner)
    assert again.returncode == 0, again.describe()
    assert "24 already rendered, 0 to render" in again.stdout
    assert not list(out.glob(".references-*"))
    pipelines = _manifest(out)["pipelines"]
    assert [(p["technique"], p["images"], p["images_this_run"]) for p in pipelines] == [
        ("compute", 24, 0)
    ], pipelines


def test_a_sweep_interrupted_in_its_reference_says_so_and_resumes_it(
    runner: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    args = [
        sys.executable, "-m", "vkvol", "sweep", str(FIREBALL), "--out", str(out),
        "--param", "render.steps=16,32", "--set", "image.width=96", "--set", "image.height=96",
        "--set", 'sweep.reference="fp64"',
    ]  # fmt: skip

    def in_the_reference(process: subprocess.Popen[str]) -> None:
        deadline = time.monotonic() + 120
        while not list((out / "references").glob("*.partial.npz")):
            if process.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"the reference finished or never began (exit {process.poll()})")
            time.sleep(0.02)

    process, stdout, stderr = _interrupted(args, runner, in_the_reference)
    assert process.returncode == 130, f"{stdout}\n{stderr}"
    # Before, it said the points were rendered and to "run again to render the rest".
    assert "interrupted while making the references: 2 of 2 points are rendered" in stderr, stderr
    assert "resumes at its last step doubling" in stderr and "render the rest" not in stderr
    assert list((out / "references").glob("*.partial.npz")), "the cut reference's doublings"
    resumed = run_cli(*args[3:], runner=runner)
    assert resumed.returncode == 0, resumed.describe()
    assert "0 point(s) rendered, 2 reused" in resumed.stdout, resumed.stdout
    assert not list((out / "references").glob("*.partial.npz")), "removed once complete"


def test_one_sweep_at_a_time_per_folder(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    out.mkdir()
    descriptor = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running sweep holds it
        busy = run_cli("sweep", BOX, "--out", out, "--param", "render.steps=4,8", runner=runner)
    finally:
        os.close(descriptor)
    assert busy.returncode == 1, busy.describe()
    assert "another vkvol process is writing into" in busy.stderr, busy.stderr
    assert not (out / "points").exists() and not (out / "manifest.json").exists()


def test_bad_sweeps_are_named_before_anything_renders(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    cases = [
        (["--param", "render.stepz=1,2"], "render.stepz: unknown key"),
        (["--param", "render.steps=8,0"], "render.steps = 0: must be >= 1"),
        (["--param", "render.steps=8,16", "--budget", "psnr=3"], "--budget psnr=3"),
        (["--param", "render.steps=8", "--param", "volume.density=1,2", "--zip"], "as many"),
        (["--param", "sweep.repeat=1,2"], "cannot be swept"),
        (["--param", "render.steps=8", "--set", 'sweep.reference="closed-form"'], "closed-form"),
        ([], "needs at least one --param"),
    ]
    for extra, message in cases:
        done = run_cli(
            "sweep", FIREBALL, "--out", out, *extra, "--set", "sweep.params={}", runner=runner
        )
        assert done.returncode == 2, (extra, done.describe())
        assert message in done.stderr, (extra, done.stderr)
        assert not out.exists(), extra  # refused before the output folder is made
    # A --device that names no device: the runner's exit status and one clear line, before
    # anything is made.
    done = run_cli(
        "sweep", BOX, "--out", out, "--param", "render.steps=4,8", "--device", "nodev",
        runner=runner,
    )  # fmt: skip
    assert done.returncode == 3, done.describe()
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "--device nodev: no such Vulkan device" in lines[0], done.stderr
    assert "kept in" not in done.stderr and not out.exists()


def test_an_image_equal_to_its_reference_and_a_changed_include(
    runner: Path, tmp_path: Path
) -> None:
    """A point with nothing in it equals its reference exactly (PSNR infinite, FLIP 0); and a
    user function's own #include is part of the points' keys, so changing it renders again."""
    out = tmp_path / "empty"
    done = run_cli(
        "sweep", BOX, "--out", out, "--param", "volume.density=0,1", "--repeat", "1",
        "--set", "image.width=32", "--set", "image.height=32", runner=runner,
    )  # fmt: skip
    assert done.returncode == 0, done.describe()
    empty = next(p for p in _manifest(out)["points"] if p["values"]["volume.density"] == 0)
    assert empty["errors"]["flip"] == 0 and empty["errors"]["psnr_db"] is None

    folder = tmp_path / "user"
    folder.mkdir()
    (folder / "helper.glsl").write_text("#define VKVOL_TEST_SCALE 1.0\n")
    (folder / "ball.glsl").write_text(
        '#include "helper.glsl"\n'
        "VolumeSample vkvol_volume(vec3 position) {\n"
        "  float r2 = dot(position, position);\n"
        "  return VolumeSample(VKVOL_TEST_SCALE * pc.density * exp(-4.0 * r2), vec3(1.0));\n"
        "}\n"
    )
    scene = folder / "ball.toml"
    scene.write_text(
        (SCENES / "user-volume.toml").read_text().replace("user/soft_sphere.glsl", "ball.glsl")
    )
    args = [
        "sweep", scene, "--out", tmp_path / "ball", "--param", "render.steps=8,16",
        "--repeat", "1", "--set", "image.width=32", "--set", "image.height=32",
    ]  # fmt: skip
    first = run_cli(*args, runner=runner)
    assert first.returncode == 0, first.describe()
    (folder / "helper.glsl").write_text("#define VKVOL_TEST_SCALE 0.0\n")
    second = run_cli(*args, runner=runner)
    assert second.returncode == 0, second.describe()
    assert "0 already rendered, 2 to render" in second.stdout, second.stdout
    alpha = [
        read_exr(tmp_path / "ball" / p["exr"])[..., 3].max()
        for p in _manifest(tmp_path / "ball")["points"]
    ]
    assert max(alpha) == 0.0  # rendered with the new include


def test_a_rerun_renders_again_a_point_whose_files_were_damaged(
    runner: Path, tmp_path: Path
) -> None:
    """A resume verifies what it reuses against the digests the records hold: a PNG left empty
    (a full disk) or an EXR changed since is rendered again; the others are reused."""
    out = tmp_path / "sweep"
    args = [
        "sweep", BOX, "--out", out, "--param", "render.steps=4,8,16", "--repeat", "1",
        "--set", "image.width=24", "--set", "image.height=24",
    ]  # fmt: skip
    assert run_cli(*args, runner=runner).returncode == 0
    points = _manifest(out)["points"]
    (out / points[0]["png"]).write_bytes(b"")
    exr = out / points[1]["exr"]
    data = exr.read_bytes()
    exr.write_bytes(data[:-1] + bytes([data[-1] ^ 0xFF]))
    again = run_cli(*args, runner=runner)
    assert again.returncode == 0, again.describe()
    assert "1 already rendered, 2 to render" in again.stdout, again.stdout
    assert (out / points[0]["png"]).stat().st_size > 0


def test_one_impossible_point_fails_alone(runner: Path, tmp_path: Path) -> None:
    """A point the driver cuts short (12,000 fireball steps on lavapipe) fails alone: the other
    points are rendered and scored, the report and the manifest list it with its reason, and
    the sweep exits 5. Before, the whole sweep failed with 0 points rendered."""
    out = tmp_path / "sweep"
    done = run_cli(
        "sweep", FIREBALL, "--out", out, "--param", "render.steps=8,12000,16", "--repeat", "1",
        "--set", "image.width=16", "--set", "image.height=16",
        "--set", 'sweep.reference="converged"', "--set", "sweep.reference_steps=96",
        runner=runner,
    )  # fmt: skip
    assert done.returncode == 5, done.describe()
    assert "vkvol: failed point" in done.stdout + done.stderr
    assert "1 point(s) failed alone" in done.stderr
    manifest = _manifest(out)
    assert sorted(p["values"]["render.steps"] for p in manifest["points"]) == [8, 16]
    assert all(p["errors"] is not None for p in manifest["points"])
    (failed,) = manifest["failed"]
    assert "render.steps=12000" in failed and "the driver cut the loops of" in failed
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Failed (1)" in report and "render.steps=12000" in report


def test_a_sweep_of_a_million_points_is_refused_at_once(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    million = ["--param", "render.steps=1:1000:1000", "--param", "volume.time=0:1:1000"]
    started = time.monotonic()
    done = run_cli("sweep", FIREBALL, "--out", out, *million, runner=runner)
    assert time.monotonic() - started < 30, "counted, not expanded"
    assert done.returncode == 2, done.describe()
    assert done.stderr == (
        "vkvol: error: the sweep has 1000000 points (render.steps has 1000 values, volume.time "
        "has 1000), over the limit of 10000 (MAX_SWEEP_POINTS); sweep fewer values, or raise "
        "the limit with --max-points N\n"
    )
    assert not out.exists()
    # A trillion values of one range are counted, never made.
    huge = run_cli("sweep", FIREBALL, "--out", out, "--param", "render.steps=1:64:1000000000000")
    assert huge.returncode == 2 and "the sweep has 1000000000000 points" in huge.stderr
    # --max-points raises (or lowers) the limit; past it, the points are checked as usual.
    two = ["--param", "render.steps=4,8"]
    lowered = run_cli("sweep", BOX, "--out", out, *two, "--max-points", "1")
    assert lowered.returncode == 2 and "over the limit of 1 (--max-points 1)" in lowered.stderr
    raised = run_cli(
        "sweep", FIREBALL, "--out", out, "--param", "render.steps=0:999:1000",
        "--param", "volume.time=0:1:11", "--max-points", "11000",
    )  # fmt: skip
    assert raised.returncode == 2, raised.describe()
    assert "sweep point 0 (render.steps = 0, volume.time = 0.0): " in raised.stderr
    for bad in ("0", "-5", "ten"):
        usage = run_cli("sweep", BOX, "--out", out, *two, "--max-points", bad)
        assert usage.returncode == 2, usage.describe()
        assert f"argument --max-points: {bad!r}" in usage.stderr or (
            f"argument --max-points: {bad}: must be >= 1" in usage.stderr
        ), usage.stderr
    assert not out.exists()
