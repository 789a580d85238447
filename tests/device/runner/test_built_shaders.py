"""The built-in shader permutations the build compiles into build/shaders/ (the list in
shaders/CMakeLists.txt): exactly those modules are there, and each is valid Vulkan 1.2 SPIR-V."""

from __future__ import annotations

import re
import shutil

from support.paths import REPO_ROOT, SHADERS
from support.runner import run

SPIRV_DIR = REPO_ROOT / "build" / "shaders"


def permutations() -> dict[str, str]:
    """name -> source of each `"name|source|stage|defines"` entry of the build's list."""
    text = (SHADERS / "CMakeLists.txt").read_text(encoding="utf-8")
    block = re.search(r"set\(permutations\s+(.*?)\)\s*$", text, re.S | re.M)
    assert block is not None, "no set(permutations ...) in shaders/CMakeLists.txt"
    entries = re.findall(r'"([^"|]+)\|([^"|]+)\|(comp|vert|frag)\|[^"]*"', block.group(1))
    assert len(entries) == block.group(1).count('"') // 2, "an entry the pattern does not read"
    names = [name for name, _, _ in entries]
    assert len(set(names)) == len(names), names
    return {name: source for name, source, _ in entries}


def test_the_permutation_list_is_read() -> None:
    built = permutations()
    assert {"march.homogeneous_box", "box_proxy.vert", "march.fireball.classic"} <= set(built)
    assert all((SHADERS / source).is_file() for source in built.values()), built


def test_the_build_makes_exactly_the_listed_modules_and_each_is_valid() -> None:
    spirv_val = shutil.which("spirv-val")
    assert spirv_val, "spirv-val is not installed (Debian package spirv-tools)"
    modules = sorted(SPIRV_DIR.glob("*.spv"))
    assert sorted(module.stem for module in modules) == sorted(permutations()), (
        f"{SPIRV_DIR}: rebuild (cmake --build build)"
    )
    failures = []
    for module in modules:
        completed = run([spirv_val, "--target-env", "vulkan1.2", module])
        if completed.returncode != 0:
            failures.append(f"{module.name}: {completed.stderr.strip() or completed.stdout}")
    assert not failures, "\n".join(failures)
