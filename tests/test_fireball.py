"""End-to-end render of the procedural fireball: sane pixels, outputs, manifest and protocol."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from conftest import RenderScene
from support import SCENES, assert_validation_clean, png_size, read_exr_header, run
from vkvol.job.build import build_job, write_job
from vkvol.job.stage import Stager
from vkvol.scene import load_scene

SCENE = SCENES / "fireball.toml"
# A quarter of the scene's size, so that lavapipe (on the CPU) renders it in well under a second.
SIZE = 128


def test_fireball(render_scene: RenderScene) -> None:
    rendered = render_scene(SCENE, f"image.width={SIZE}", f"image.height={SIZE}")
    pixels = rendered.pixels()
    assert pixels.shape == (SIZE, SIZE, 4)
    assert np.all(np.isfinite(pixels)), "NaN or Inf in the image"
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    assert alpha.min() >= 0.0 and alpha.max() <= 1.0, (alpha.min(), alpha.max())
    assert rgb.min() >= 0.0, rgb.min()

    for corner in [(0, 0), (0, -1), (-1, 0), (-1, -1)]:
        assert alpha[corner] < 1e-3, f"corner {corner} alpha {alpha[corner]}"
        assert rgb[corner].max() < 1e-3, f"corner {corner} rgb {rgb[corner]}"

    centre = pixels[SIZE // 2 - 2 : SIZE // 2 + 2, SIZE // 2 - 2 : SIZE // 2 + 2]
    assert centre[..., 3].min() > 0.8, "the core is opaque-ish"
    assert centre[..., :3].mean() > 0.5, "the core glows"
    assert centre[..., 0].mean() >= centre[..., 2].mean(), "fire is red-yellow, not blue"
    # The flame is round-ish and fades out: a ring well inside the corners is thinner.
    assert alpha[SIZE // 2, 4] < centre[..., 3].mean()

    image = rendered.image()
    assert image["name"] == "fireball"
    assert (image["width"], image["height"]) == (SIZE, SIZE)
    assert image["gpu_ms"] > 0
    assert image["samples"] > 0
    assert isinstance(image["shader_hash"], str) and image["shader_hash"]
    assert image["metadata"]["image"]["width"] == SIZE
    device = rendered.manifest["device"]
    assert isinstance(device["name"], str) and device["name"]
    assert isinstance(device["driver_name"], str) and device["driver_name"]

    assert rendered.path("exr") == rendered.out_dir / "fireball.exr"
    assert rendered.path("png") == rendered.out_dir / "fireball.png"
    assert png_size(rendered.path("png")) == (SIZE, SIZE)

    header = read_exr_header(rendered.path("exr"))
    assert header["vkvol:shader_hash"] == image["shader_hash"]
    metadata = json.loads(header["vkvol:metadata"])
    assert metadata["volume"]["kind"] == "fireball"
    assert metadata["image"] == {"width": SIZE, "height": SIZE}
    assert metadata["render"]["steps"] == 128

    assert str(rendered.out_dir / "fireball.exr") in rendered.completed.stdout
    assert str(rendered.out_dir / "fireball.png") in rendered.completed.stdout


def test_runner_event_protocol(runner: Path, tmp_path: Path) -> None:
    """The runner's stdout is JSON lines: start and compiled (per permutation) before any image,
    one image event per image, in order, and done last."""
    scene = load_scene(SCENE, ["image.width=32", "image.height=24", "render.steps=16"])
    out = tmp_path / "out"
    job_path = write_job(build_job(scene, "fireball", Stager(out)), out)
    completed = run([runner, "render", job_path, "--out", out, "--validation"])
    assert completed.returncode == 0, completed.describe()
    events = [json.loads(line) for line in completed.stdout.splitlines() if line.strip()]
    assert all(isinstance(event, dict) for event in events), events
    kinds = [event["event"] for event in events]
    assert kinds.count("start") == 1 and kinds.count("done") == 1, kinds
    assert kinds[-1] == "done", kinds
    assert kinds.count("compiled") == 1, "one shader permutation"
    first_image = kinds.index("image")
    assert kinds.index("start") < first_image and kinds.index("compiled") < first_image, kinds
    (start,) = [event for event in events if event["event"] == "start"]
    assert start["images"] == 1
    (image_event,) = [event for event in events if event["event"] == "image"]
    assert image_event["index"] == 0 and image_event["images"] == 1
    assert image_event["name"] == "fireball"
    assert image_event["gpu_ms"] > 0
    done = events[-1]
    assert Path(done["manifest"]) == out / "manifest.json"
    manifest = json.loads((out / "manifest.json").read_text())
    assert_validation_clean(manifest)
    assert (manifest["images"][0]["width"], manifest["images"][0]["height"]) == (32, 24)
    assert png_size(out / "fireball.png") == (32, 24)
