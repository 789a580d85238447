"""The runner's stdout protocol (docs/job-format.md, "Runner output"), held explicitly here (and
by support.runner on every render): JSON lines that read as the event models, a `compiled` event
per permutation before `start`, an `image` event per image in order and `done` last, agreeing
with the manifest."""

from __future__ import annotations

import json
from pathlib import Path

from support.jobs import job_dict
from support.paths import SCENES
from support.runner import render_job
from vkvol.job.manifest import CompiledEvent, DoneEvent, ImageEvent, StartEvent
from vkvol.scene import load_scene


def test_runner_event_protocol(runner: Path, tmp_path: Path) -> None:
    sets = ["image.width=32", "image.height=24", "render.steps=16"]
    scene = load_scene(SCENES / "fireball.toml", sets)
    job = job_dict(scene, "fireball", tmp_path)
    jittered = load_scene(SCENES / "fireball.toml", [*sets, "render.jitter=true"])
    (second,) = job_dict(jittered, "jittered", tmp_path)["images"]
    job["images"].append(second)  # another permutation
    render = render_job(job, tmp_path, runner=runner)
    lines = [json.loads(line) for line in render.completed.stdout.splitlines() if line.strip()]
    assert all(isinstance(line, dict) for line in lines), lines
    events = render.events
    assert [type(e) for e in events] == [
        CompiledEvent, CompiledEvent, StartEvent, ImageEvent, ImageEvent, DoneEvent,
    ]  # fmt: skip
    start = events[2]
    assert isinstance(start, StartEvent) and start.images == 2
    assert start.device == render.manifest.device.name
    images = [e for e in events if isinstance(e, ImageEvent)]
    assert [(e.index, e.name, e.images) for e in images] == [(0, "fireball", 2), (1, "jittered", 2)]
    assert all(e.gpu_ms > 0 and e.samples > 0 for e in images)
    shaders = {e.shader for e in events if isinstance(e, CompiledEvent)}
    assert {e.shader_hash for e in images} == shaders and len(shaders) == 2
    done = events[-1]
    assert isinstance(done, DoneEvent) and Path(done.manifest) == render.out_dir / "manifest.json"
    assert [(i.width, i.height) for i in render.manifest.images] == [(32, 24), (32, 24)]
