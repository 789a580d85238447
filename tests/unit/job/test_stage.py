"""Staging a job's files into its folder (vkvol.job.stage): content-addressed copies under
inputs/, reused by a second job, independent of the originals once staged, a user function's
include closure (its own files only, a bound that names itself), and the runner's messages
mapped back to the files the user wrote."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from support.jobs import STAGED_FILE, STAGED_SHADERS, STAGED_USER
from support.paths import SHADERS
from vkvol.job.stage import MAX_INCLUDED_FILES, StageError, Stager


def test_a_data_file_is_copied_under_its_content_and_reused(tmp_path: Path) -> None:
    source = tmp_path / "elsewhere" / "cloud.raw"
    source.parent.mkdir()
    source.write_bytes(b"\x01\x02\x03")
    job_dir = tmp_path / "job"
    first = Stager(job_dir).data_file(source)
    assert STAGED_FILE.fullmatch(first), first
    assert first.endswith("/cloud.raw")
    # Same content under another name and folder: the same digest, its own name.
    twin = tmp_path / "other" / "twin.raw"
    twin.parent.mkdir()
    twin.write_bytes(source.read_bytes())
    second = Stager(job_dir).data_file(twin)
    assert second.split("/")[1] == first.split("/")[1]
    # A second job into the folder reuses the copy; nothing else is written.
    before = sorted(p for p in (job_dir / "inputs").rglob("*"))
    assert Stager(job_dir).data_file(source) == first
    assert sorted(p for p in (job_dir / "inputs").rglob("*")) == before


def test_a_staged_copy_does_not_follow_the_original(tmp_path: Path) -> None:
    """Copies, not links: rewriting the original in place leaves the staged input as it was,
    and staging the new content gives it a new name."""
    source = tmp_path / "v.raw"
    source.write_bytes(b"old")
    job_dir = tmp_path / "job"
    staged = Stager(job_dir).data_file(source)
    with open(source, "r+b") as file:  # in place, same inode
        file.write(b"new")
    assert (job_dir / staged).read_bytes() == b"old"
    assert (job_dir / staged).stat().st_ino != source.stat().st_ino
    restaged = Stager(job_dir).data_file(source)
    assert restaged != staged
    assert (job_dir / restaged).read_bytes() == b"new"


def test_a_file_inside_the_job_folder_keeps_its_path(tmp_path: Path) -> None:
    asset = tmp_path / "assets" / "maxgrid.raw"
    asset.parent.mkdir()
    asset.write_bytes(b"grid")
    assert Stager(tmp_path).data_file(asset) == "assets/maxgrid.raw"
    assert not (tmp_path / "inputs").exists()


def test_the_shader_tree_is_staged_whole_and_once(tmp_path: Path) -> None:
    stager = Stager(tmp_path)
    tree = stager.shader_tree(SHADERS)
    assert STAGED_SHADERS.fullmatch(stager.relative(tree)), tree
    expected = sorted(
        p.relative_to(SHADERS)
        for p in SHADERS.rglob("*")
        if p.is_file() and p.suffix in (".glsl", ".h")
    )
    assert sorted(p.relative_to(tree) for p in tree.rglob("*") if p.is_file()) == expected
    for relative in expected:
        assert (tree / relative).read_bytes() == (SHADERS / relative).read_bytes()
    assert Stager(tmp_path).shader_tree(SHADERS) == tree
    # No temporary folder is left behind.
    assert [p.name for p in (tmp_path / "inputs").iterdir()] == [tree.name]


def test_a_changed_shader_gets_a_new_tree(tmp_path: Path) -> None:
    import shutil

    shaders = tmp_path / "shaders"
    shutil.copytree(SHADERS, shaders)
    job_dir = tmp_path / "job"
    before = Stager(job_dir).shader_tree(shaders)
    march = shaders / "techniques" / "march.comp.glsl"
    march.write_text(march.read_text() + "\n// changed\n")
    after = Stager(job_dir).shader_tree(shaders)
    assert after != before
    assert (after / "techniques" / "march.comp.glsl").read_text().endswith("// changed\n")


def test_one_stager_stages_a_shader_tree_once_for_all_its_jobs(tmp_path: Path) -> None:
    """A sweep's stager lists and hashes the tree at its first job only (a 500-point plan spent
    half its time doing it again for every point); every job names that copy."""
    import shutil

    shaders = tmp_path / "shaders"
    shutil.copytree(SHADERS, shaders)
    stager = Stager(tmp_path / "job")
    first = stager.shader_tree(shaders)
    march = shaders / "techniques" / "march.comp.glsl"
    march.write_text(march.read_text() + "\n// edited during the sweep\n")
    assert stager.shader_tree(shaders) == first
    assert "edited" not in (first / "techniques" / "march.comp.glsl").read_text()
    assert Stager(tmp_path / "job").shader_tree(shaders) != first, "the next run sees the edit"


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_a_user_function_is_staged_with_its_own_includes(tmp_path: Path) -> None:
    """Followed: includes found beside the including file, recursively, through a cycle.
    Not copied: vkvol's own headers (not beside the file) and files it does not include."""
    ball = write(
        tmp_path / "fx" / "ball.glsl",
        '#include "lib/shape.glsl"\n#include "vkvol_noise.glsl"\nfloat ball;\n',
    )
    write(tmp_path / "fx" / "lib" / "shape.glsl", '#include "../common.glsl"\nfloat shape;\n')
    write(tmp_path / "fx" / "common.glsl", "  #  include <lib/shape.glsl>\nfloat common;\n")
    write(tmp_path / "fx" / "unused.glsl", "float unused;\n")
    job_dir = tmp_path / "job"
    stager = Stager(job_dir)
    staged = stager.user_function(ball)
    folder = staged.parent
    assert STAGED_USER.fullmatch(stager.relative(folder)), folder
    assert sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()) == [
        "ball.glsl",
        "common.glsl",
        "lib/shape.glsl",
    ]
    assert staged.read_bytes() == ball.read_bytes()
    # The runner's message about a staged file names the user's file.
    message = f"{folder}/lib/shape.glsl:2: error: 'x' : undeclared identifier"
    assert stager.original_names(message) == (
        f"{tmp_path / 'fx' / 'lib' / 'shape.glsl'}:2: error: 'x' : undeclared identifier"
    )


def test_an_include_closure_past_its_bound_is_refused_naming_it(tmp_path: Path) -> None:
    count = MAX_INCLUDED_FILES + 1
    for i in range(count):
        nxt = f'#include "f{i + 1}.glsl"\n' if i + 1 < count else ""
        write(tmp_path / f"f{i}.glsl", f"{nxt}float f{i};\n")
    with pytest.raises(StageError, match=r"MAX_INCLUDED_FILES") as raised:
        Stager(tmp_path / "job").user_function(tmp_path / "f0.glsl")
    assert str(tmp_path / "f0.glsl") in str(raised.value)
    assert f"more than {MAX_INCLUDED_FILES} files" in str(raised.value)
    assert not (tmp_path / "job" / "inputs").exists() or not any(
        p.name.startswith("user-") for p in (tmp_path / "job" / "inputs").iterdir()
    )
    # At the bound it is staged.
    (tmp_path / f"f{count - 2}.glsl").write_text(f"float f{count - 2};\n")
    staged = Stager(tmp_path / "job").user_function(tmp_path / "f0.glsl")
    assert len([p for p in staged.parent.iterdir() if p.is_file()]) == MAX_INCLUDED_FILES


def test_a_missing_data_file_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "no-such.raw"
    with pytest.raises(StageError, match=re.escape(f"{missing}: cannot read")):
        Stager(tmp_path / "job").data_file(missing)
    assert not (tmp_path / "job").exists()
