"""The runner's probe mode from Python: a probe shader (shaders/probes/) run over rows of cases on
the Vulkan device, one vec4 of results per case, and the result of one checked case."""

from __future__ import annotations

import json
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..paths import repo_root

__all__ = ["F32", "CaseResult", "ProbeError", "run_probe"]

F32 = np.float32


@dataclass
class CaseResult:
    suite: str
    case: str
    measured: str
    bound: str
    passed: bool


class ProbeError(Exception):
    pass


def run_probe(
    runner: Path,
    probe: str,
    cases: npt.NDArray[np.float32],
    validation: bool = True,
    device: str | None = None,
) -> npt.NDArray[np.float32]:
    """Run shaders/probes/PROBE.comp.glsl over the rows of `cases` (float32, 4k floats each);
    returns one vec4 of results per case."""
    root = repo_root()
    shaders = root / "shaders"
    cases = np.ascontiguousarray(cases, dtype=F32)
    with tempfile.TemporaryDirectory(prefix="vkvol-probe-") as temporary:
        work = Path(temporary)
        cases.tofile(work / "in.bin")
        args = [
            str(runner),
            "probe",
            str(shaders / "probes" / f"{probe}.comp.glsl"),
            "--input",
            str(work / "in.bin"),
            "--output",
            str(work / "out.bin"),
            "--cases",
            str(len(cases)),
            "--output-bytes",
            str(len(cases) * 16),
            "-I",
            str(shaders / "include"),
            "-I",
            str(shaders),
        ]
        if validation:
            args.append("--validation")
        if device:
            args += ["--device", device]
        done = subprocess.run(args, capture_output=True, text=True, timeout=600)
        if done.returncode != 0:
            raise ProbeError(f"probe {probe} failed (exit {done.returncode}): {done.stderr}")
        info = json.loads(done.stdout.splitlines()[-1])
        if validation and info["validation_messages"] != 0:
            raise ProbeError(f"probe {probe}: {info['validation_messages']} validation messages")
        return np.fromfile(work / "out.bin", dtype=F32).reshape(len(cases), 4)
