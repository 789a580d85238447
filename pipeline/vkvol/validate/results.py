"""Running `vkvol-runner validate` on a tree's files and reading its verdicts: one JSON line per
file, read through one model (`FileResult`, unknown keys refused), and the places
(file, line, message) its message names."""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, ValidationError

from ..runner.locate import find_runner
from .config import Module
from .contract import mismatch

__all__ = [
    "TARGET_ENVS",
    "FileResult",
    "Place",
    "ValidateError",
    "places_in",
    "validate_modules",
]

TARGET_ENVS = ("vulkan1.0", "vulkan1.1", "vulkan1.2", "vulkan1.3")
Status = Literal["pass", "fail", "skip"]
# "FILE:LINE: message", as glslang and the runner write a place (the message may say which
# compile step failed first: "shader compile failed: FILE:LINE: ...").
_PLACE = re.compile(r"^(?:[a-zA-Z -]+: )?(?P<file>[^:\n]+):(?P<line>\d+): (?P<message>.*)$")


class ValidateError(Exception):
    """The runner could not validate (a bad option, it crashed, its output unreadable)."""


class Place(BaseModel):
    file: str
    line: int
    message: str


class FileResult(BaseModel):
    """One file's verdict, as `vkvol-runner validate` prints it."""

    model_config = ConfigDict(extra="forbid")

    file: str
    stage: str
    status: Status
    message: str
    spirv_bytes: int
    instructions: int
    cached: bool
    defines: dict[str, str]
    spirv: str | None = None
    reflection: dict[str, Any] | None = None  # asked for when the tree declares its interface

    @property
    def label(self) -> str:
        """The file, with its defines when it is one permutation of several."""
        if not self.defines:
            return self.file
        return f"{self.file} [{', '.join(f'{k}={v}' for k, v in sorted(self.defines.items()))}]"

    def places(self) -> list[Place]:
        return places_in(self.message, self.file)


def places_in(message: str, default_file: str) -> list[Place]:
    """The (file, line, message) of each line of `message` that names one; a message with none
    is placed at `default_file`, line 1."""
    found = []
    for text in message.splitlines():
        match = _PLACE.match(text.strip())
        if match:
            found.append(Place(file=match["file"], line=int(match["line"]),
                               message=match["message"]))  # fmt: skip
    if not found and message:
        found.append(Place(file=default_file, line=1, message=message.splitlines()[0]))
    return found


def validate_modules(
    modules: Sequence[Module],
    *,
    target_env: str = "vulkan1.2",
    jobs: int | None = None,
    emit_spirv: Path | None = None,
    cache_dir: Path | None = None,
    no_cache: bool = False,
    runner: Path | None = None,
) -> list[FileResult]:
    """Each module's verdict, in the order given. Modules are cached by content in `cache_dir`
    (default: the runner's, as `render` uses), or not at all with `no_cache`."""
    if not modules:
        return []
    command = [str(runner or find_runner()), "validate", "--target-env", target_env]
    if jobs is not None:
        command += ["--jobs", str(jobs)]
    if emit_spirv is not None:
        command += ["--emit-spirv", str(emit_spirv)]
    if no_cache:
        command += ["--no-cache"]
    elif cache_dir is not None:
        command += ["--cache-dir", str(cache_dir)]
    listing = [
        {
            "file": str(m.file),
            "defines": m.defines,
            "include_dirs": [str(d) for d in m.include_dirs],
            "interface": m.interface,
            "reflect": m.contract is not None,
        }
        for m in modules
    ]
    with tempfile.NamedTemporaryFile("w", suffix=".json", encoding="utf-8") as file:
        json.dump(listing, file)
        file.flush()
        done = subprocess.run([*command, "--list", file.name], capture_output=True, text=True,
                              check=False)  # fmt: skip
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    if done.returncode not in (0, 2) or len(lines) != len(modules):
        detail = done.stderr.strip() or f"{len(lines)} verdicts for {len(modules)} modules"
        raise ValidateError(f"vkvol-runner validate exited {done.returncode}: {detail}")
    try:
        results = [FileResult.model_validate_json(line) for line in lines]
    except ValidationError as problem:
        raise ValidateError(f"vkvol-runner validate: unreadable verdict: {problem}") from None
    for module, result in zip(modules, results, strict=True):
        if module.contract is None or result.status != "pass" or result.reflection is None:
            continue
        wrong = mismatch(module.contract, result.reflection)
        if wrong is not None:
            result.status = "fail"
            result.message = (
                f"{result.file}: does not match the interface in {module.contract_file}: {wrong}"
            )
    return results
