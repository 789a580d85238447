"""The shader files of a tree: every file named for a stage, as glslangValidator reads the name
(`name.frag`, or `name.frag.glsl`), in sorted order; files named otherwise (`.glsl`, `.h`) are
only included by others and are not compiled on their own."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

__all__ = ["MAX_FILES", "STAGE_EXTENSIONS", "DiscoverError", "shader_files", "stage_files"]

# glslangValidator's stage extensions (its -S names), the runner's stage table's (stage_of).
STAGE_EXTENSIONS = (
    "vert", "tesc", "tese", "geom", "frag", "comp", "task", "mesh",
    "rgen", "rint", "rahit", "rchit", "rmiss", "rcall",
)  # fmt: skip
# The most files one validation takes: a bound that names itself (the runner's is larger).
MAX_FILES = 20000


class DiscoverError(ValueError):
    """A path that is not there, or a tree with more shader files than MAX_FILES."""


def stage_of(path: Path) -> str | None:
    """The stage extension of a file's name (`frag` for `a.frag` and `a.frag.glsl`), or None."""
    name = path.name.removesuffix(".glsl") if path.name.endswith(".glsl") else path.name
    suffix = name.rpartition(".")[2] if "." in name else ""
    return suffix if suffix in STAGE_EXTENSIONS else None


def stage_files(root: Path, patterns: Iterable[str] = ("**/*",)) -> list[Path]:
    """The stage files below `root` that match the glob `patterns`, hidden folders and files
    left out, sorted."""
    found: set[Path] = set()
    for pattern in patterns:
        for path in root.glob(pattern):
            hidden = any(part.startswith(".") for part in path.relative_to(root).parts)
            if not hidden and stage_of(path) is not None and path.is_file():
                found.add(path)
    return sorted(found)


def shader_files(paths: Iterable[Path], max_files: int = MAX_FILES) -> list[Path]:
    """The stage files among `paths`: a file as it is (named for a stage or not: then it is an
    error), a folder searched below it, hidden folders left out. Sorted, each once."""
    found: set[Path] = set()
    for path in paths:
        if path.is_file():
            if stage_of(path) is None:
                raise DiscoverError(
                    f"{path}: not named for a shader stage (name.EXT or name.EXT.glsl, EXT one "
                    f"of {', '.join(STAGE_EXTENSIONS)})"
                )
            found.add(path)
        elif path.is_dir():
            found.update(stage_files(path))
            if len(found) > max_files:
                raise DiscoverError(
                    f"{path}: more than {max_files} shader files (MAX_FILES); "
                    "validate the tree in parts"
                )
        else:
            raise DiscoverError(f"{path}: no such file or folder")
    return sorted(found)
