"""`vkvol-runner compile`: a feature whose define is left off is not in the module. The shadow
march adds exactly its two loops (chunks, and the unrolled chunk), lighting adds code, and a
module without either is smaller still."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from support.jobs import kind_id
from support.paths import SHADERS
from support.runner import run, run_runner


def spirv_instructions(runner: Path, folder: Path, name: str, defines: list[str]) -> list[str]:
    spv = folder / f"{name}.spv"
    args: list[str | Path] = ["compile", SHADERS / "techniques" / "march.comp.glsl"]
    args += ["-I", SHADERS / "include", "-I", SHADERS, "-o", spv]
    for define in defines:
        args += ["-D", define]
    done = run_runner(*args, runner=runner)
    assert done.returncode == 0, done.describe()
    listing = run(["spirv-dis", "--raw-id", spv])
    assert listing.returncode == 0, listing.describe()
    text = listing.stdout
    return [line.strip() for line in text.splitlines() if re.match(r"\s*(%\S+ = )?Op", line)]


@pytest.mark.parametrize("kind", ["homogeneous-box", "fireball"])
def test_a_feature_left_off_is_not_in_the_module(runner: Path, tmp_path: Path, kind: str) -> None:
    base = [f"VKVOL_VOLUME_KIND={kind_id(kind)}", "VKVOL_FEATURE_LIGHTING=1"]
    plain = spirv_instructions(runner, tmp_path, "plain", base)
    shadowed = spirv_instructions(runner, tmp_path, "shadowed", [*base, "VKVOL_FEATURE_SHADOWS=1"])
    loops = [sum(op.startswith("OpLoopMerge") for op in module) for module in (plain, shadowed)]
    # The shadow march is the extra loops: chunks, and the chunk unrolled VKVOL_MARCH_UNROLL times
    # (glslang keeps [[unroll]] loops as loops with an unroll hint).
    assert loops[1] == loops[0] + 2, loops
    assert len(plain) < len(shadowed)
    minimal = spirv_instructions(
        runner, tmp_path, "minimal", [f"VKVOL_VOLUME_KIND={kind_id(kind)}"]
    )
    assert len(minimal) < len(plain)  # no lighting code either
