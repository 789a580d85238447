"""The built-in shaders the build compiles into build/shaders/ are valid Vulkan 1.2 SPIR-V."""

from __future__ import annotations

import shutil

from support import REPO_ROOT, run

SPIRV_DIR = REPO_ROOT / "build" / "shaders"


def test_built_shaders_pass_spirv_val() -> None:
    spirv_val = shutil.which("spirv-val")
    assert spirv_val, "spirv-val is not installed (Debian package spirv-tools)"
    modules = sorted(SPIRV_DIR.glob("*.spv"))
    assert len(modules) >= 2, f"expected the built shaders in {SPIRV_DIR}, found {modules}"
    failures = []
    for module in modules:
        completed = run([spirv_val, "--target-env", "vulkan1.2", module])
        if completed.returncode != 0:
            failures.append(f"{module.name}: {completed.stderr.strip() or completed.stdout}")
    assert not failures, "\n".join(failures)
