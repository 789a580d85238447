"""Every example scene looks the same whichever technique draws it: the compute marcher, the
talk's RayMarchPS on the box's back faces ("fragment") and view-aligned slices ("slices").

Each scene is rendered by all three at a high sample count, small, with the features slices
cannot do switched off for all three (early exit, jitter, the classic loop, fixed-length steps, a
background image), and every pair must agree to a mean HDR-FLIP below 0.01; the fragment
technique runs the compute marcher's samples, so its image is the compute image exactly. The three
images go to the runner as one job, with the validation layers on.
"""

from __future__ import annotations

import copy
import tomllib
from itertools import combinations
from pathlib import Path
from typing import Any

import flip_evaluator
import numpy as np
import pytest
from support.images import assert_plausible
from support.paths import REPO_ROOT, SCENES
from support.runner import render_job
from vkvol.job.build import build_job, job_json
from vkvol.job.stage import Stager
from vkvol.scene import TECHNIQUES, parse_scene

EXAMPLES = sorted(SCENES.glob("*.toml"))
SIZE = 96  # pixels on a side
STEPS = 512  # samples per ray, or slices
FLIP_BOUND = 0.01


def comparable(raw: dict[str, Any], technique: str) -> dict[str, Any]:
    """The scene as all three techniques can draw it, at SIZE x SIZE and STEPS."""
    raw = copy.deepcopy(raw)
    render = raw.setdefault("render", {})
    for key in ("early_exit", "opacity_correction", "fp16"):
        render.pop(key, None)
    render.update(
        technique=technique,
        steps=STEPS,
        jitter=False,
        compositing="front-to-back",
        step_mode="count",
    )
    raw["image"] = {"width": SIZE, "height": SIZE}
    geometry = raw.get("geometry")
    if isinstance(geometry, dict):
        geometry.pop("background_image", None)
    return raw


@pytest.mark.parametrize("path", EXAMPLES, ids=[path.stem for path in EXAMPLES])
def test_the_three_techniques_agree(runner: Path, tmp_path: Path, path: Path) -> None:
    with open(path, "rb") as file:
        raw = tomllib.load(file)
    job: dict[str, Any] = {}
    images = []
    stager = Stager(tmp_path)
    for technique in TECHNIQUES:
        scene = parse_scene(comparable(raw, technique), str(path), base_dir=path.parent)
        built = build_job(
            scene, technique, stager, root=REPO_ROOT, origin=str(path), runner=runner,
            assets_dir=tmp_path / "assets",
        )  # fmt: skip
        one = job_json(built)
        (image,) = one.pop("images")
        assert image["technique"] == technique
        assert not job or one == job, "the techniques share the ramps, textures and pictures"
        job = one
        images.append(image)
    job["images"] = images
    render = render_job(job, tmp_path, runner=runner)
    assert [entry.technique for entry in render.manifest.images] == list(TECHNIQUES)
    pixels = render.all_pixels()
    for image in pixels.values():
        assert_plausible(image)
    if path.stem == "fireball":
        assert pixels["compute"][..., 3].max() > 0.9, "an opaque core: the pairs compare fire"

    flips = {}
    for a, b in combinations(TECHNIQUES, 2):
        reference = np.ascontiguousarray(pixels[a][..., :3])
        test = np.ascontiguousarray(pixels[b][..., :3])
        _, mean, _ = flip_evaluator.evaluate(reference, test, "HDR")
        flips[f"{a}/{b}"] = float(mean)
    print(f"{path.stem}: " + ", ".join(f"{pair} {flip:.5f}" for pair, flip in flips.items()))
    assert all(flip < FLIP_BOUND for flip in flips.values()), (path.stem, flips)
    np.testing.assert_array_equal(pixels["fragment"], pixels["compute"])
