"""`--validation`: the Khronos layer's every message fails the render (exit 4) and is counted in
the manifest, with the objects' debug names in it; a clean render says 0."""

from __future__ import annotations

from pathlib import Path

from support.jobs import image_spec, job_of
from support.runner import read_manifest, render_job, run_runner, write_job_file


def test_validation_fails_the_render_on_any_layer_message(runner: Path, tmp_path: Path) -> None:
    """Best-practices checks make the real layer speak; --validation must turn that into exit 4."""
    image = image_spec("box", camera={"eye": [2, 1, 3], "target": [0, 0, 0], "fov_y_deg": 40})
    job = write_job_file(job_of(image), tmp_path)
    layer_env = {"VK_LAYER_ENABLES": "VK_VALIDATION_FEATURE_ENABLE_BEST_PRACTICES_EXT"}
    noisy = run_runner(
        "render", job, "--out", tmp_path / "noisy", "--validation", env=layer_env, runner=runner
    )
    assert noisy.returncode == 4, noisy.describe()
    assert "vkvol-runner: validation: " in noisy.stderr
    assert "[vkvol." in noisy.stderr  # objects carry debug names in the messages
    manifest = read_manifest(tmp_path / "noisy")
    assert manifest.validation.enabled is True
    assert manifest.validation.messages > 0

    clean = render_job(job_of(image), tmp_path / "clean", runner=runner)  # asserts 0 messages
    assert clean.manifest.validation.messages == 0
