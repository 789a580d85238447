"""Refusing a job that cannot fit the device before its large files are staged.

Staging hashes and copies every data file into the job's `inputs/` folder; for a volume of
gigabytes that is most of a minute and as many gigabytes written, only for the runner to refuse
the volume for the device in a second. A scene with a data file of at least PRECHECK_BYTES is
therefore first built with its files named in place (`stage.InPlace`) and given to
`vkvol-runner check --device`, which holds it to the device's limits (the one definition of
them, runner/src/device_limits.cpp) reading no voxels.
"""

from __future__ import annotations

import json
import subprocess
import tempfile
from pathlib import Path

from ..runner.locate import find_runner
from ..runner.process import RunnerError
from ..scene import Scene, TextureVolume
from .build import TEXTURE_NAME, build_job, job_json
from .stage import InPlace

__all__ = ["PRECHECK_BYTES", "check_fits_before_staging"]

TEXTURE_PREFIX = "textures."
# A data file this large is worth a runner process (a few tenths of a second) before its copy.
PRECHECK_BYTES = 256 * 2**20


def _large(scene: Scene) -> bool:
    volume = scene.volume
    if not isinstance(volume, TextureVolume):
        return False
    try:
        return volume.file.stat().st_size >= PRECHECK_BYTES
    except OSError:
        return False  # staging names the file it cannot read


def check_fits_before_staging(
    scene: Scene,
    name: str,
    out: Path,
    *,
    device: str | None,
    runner: Path | None = None,
    assets_dir: Path | None = None,
) -> None:
    """Raise RunnerError (the runner's message and exit code, 3 for a device limit) when the
    scene's job would not fit the device; nothing is staged, and for a scene without a large
    data file nothing is run."""
    if not _large(scene):
        return
    runner = runner or find_runner()
    # Without the assets baked from the voxels (a max grid, gradients): baking reads the whole
    # volume, which is what this check comes before. The volume itself is checked; a baked
    # texture too large is still refused by the render, after it is baked.
    volume = scene.volume.model_copy(update={"empty_space_skipping": False, "gradients": False})
    # Majorant steps read the max grid too: the unbaked job steps by count.
    render = scene.render.model_copy(update={"step_mode": "count"})
    unbaked = scene.model_copy(update={"volume": volume, "render": render})
    job = build_job(unbaked, name, InPlace(out), runner=runner, assets_dir=assets_dir)
    with tempfile.NamedTemporaryFile("w", suffix=".json", encoding="utf-8") as file:
        json.dump(job_json(job), file)
        file.flush()
        command = [str(runner), "check", "--device", device or "", file.name]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode == 0:
        return
    try:
        message = str(json.loads(done.stdout.splitlines()[-1])["error"])
    except (ValueError, KeyError, IndexError):
        message = done.stderr.strip().removeprefix("vkvol-runner: error: ")
        message = message or f"{runner} check exited {done.returncode}"
    # The job's name for the scene's volume, as the scene names it.
    texture = f"{TEXTURE_PREFIX}{TEXTURE_NAME}: "
    if message.startswith(texture) and isinstance(scene.volume, TextureVolume):
        message = f"{scene.volume.file} (volume.file): {message.removeprefix(texture)}"
    raise RunnerError(message, done.returncode, "")
