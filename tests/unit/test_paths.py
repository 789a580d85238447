"""`vkvol.paths.repo_root`: the checkout the pipeline reads its shaders from, or `$VKVOL_ROOT`'s
(whose shader tree a job then stages)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from support.jobs import (
    job_dict,
    staged_shader_tree,
)
from support.paths import REPO_ROOT, SCENES
from vkvol.paths import repo_root
from vkvol.scene import (
    load_scene,
)


def test_repo_root_is_the_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VKVOL_ROOT", raising=False)
    assert repo_root() == REPO_ROOT
    assert (repo_root() / "shaders" / "techniques" / "march.comp.glsl").is_file()


def test_repo_root_override(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    root = tmp_path / "root"
    shutil.copytree(REPO_ROOT / "shaders", root / "shaders")
    march = root / "shaders" / "techniques" / "march.comp.glsl"
    march.write_text(march.read_text() + "// this checkout's own marcher\n")
    monkeypatch.setenv("VKVOL_ROOT", str(root))
    assert repo_root() == root.resolve()
    job = job_dict(load_scene(SCENES / "fireball.toml"), "fireball", tmp_path / "job")
    shader = job["images"][0]["shader"]
    tree = staged_shader_tree(shader)
    assert shader["source"] == f"{tree}/techniques/march.comp.glsl"
    assert shader["include_dirs"] == [f"{tree}/include", tree]
    # The staged tree is VKVOL_ROOT's shaders, not the checkout's.
    assert (tmp_path / "job" / shader["source"]).read_text() == march.read_text()
