"""Relocatable jobs: every file a job names, named relative to the job's folder.

A file already inside the folder (baked assets) keeps its relative path. Everything else is
placed in the folder's content-addressed store, `inputs/`:
- the shader tree (`shaders/`, its `.glsl` and `.h` files) as `inputs/shaders-<hash>/`;
- a user volume function with every file it includes from its own folders (found by following
  its `#include` lines as the runner's includer does) as `inputs/user-<hash>/`;
- data files (volumes, pictures, depth and background images) as `inputs/<hash>/<name>`.
They are copies, not links: a file the user later rewrites in place would otherwise change a
stored input under its old content's name.
`<hash>` is the first 16 hex digits of the sha256 of the content, so a second job into the same
folder reuses what is there, and a job folder moved to another machine runs unchanged. The
runner's messages name the staged copies; `original_names` maps them back to the files the user
wrote, for error messages.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
from pathlib import Path

from ..files import copy_file

__all__ = ["INPUTS_DIR", "StageError", "Stager", "file_digest", "include_closure"]

INPUTS_DIR = "inputs"
SHADER_SUFFIXES = (".glsl", ".h")
# A user function's include closure: a bound that names itself, so that a stray include of a
# huge tree is refused rather than copied.
MAX_INCLUDED_FILES = 256
_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]*["<]([^">]+)[">]', re.M)


class StageError(Exception):
    """A file a job needs cannot be staged; the message names it."""


def file_digest(path: Path) -> str:
    """The SHA-256 of a file's bytes (StageError when it cannot be read)."""
    try:
        with open(path, "rb") as file:
            return hashlib.file_digest(file, "sha256").hexdigest()
    except OSError as error:
        raise StageError(f"{path}: cannot read: {error.strerror or error}") from None


class Stager:
    """Stages the files of the jobs written into `job_dir`."""

    def __init__(self, job_dir: Path) -> None:
        self.job_dir = job_dir.absolute()
        self.store = self.job_dir / INPUTS_DIR
        self._digests: dict[Path, str] = {}
        self._names: dict[Path, Path] = {}  # staged file or folder -> what it is a copy of
        self._trees: dict[Path, Path] = {}  # shader tree -> its staged copy

    def originals(self) -> list[Path]:
        """Every file the staged copies were made from, a staged folder's files one by one."""
        files: set[Path] = set()
        for original in self._names.values():
            if original.is_dir():
                files.update(p for p in original.rglob("*") if p.suffix in SHADER_SUFFIXES)
            else:
                files.add(original)
        return sorted(files)

    # -- what jobs name ---------------------------------------------------------------------

    def relative(self, path: Path) -> str:
        """`path` (absolute, inside the job's folder) as the job names it."""
        return Path(os.path.relpath(path, self.job_dir)).as_posix()

    def data_file(self, path: Path) -> str:
        """A data file as the job names it: its path inside the folder, else its staged copy."""
        path = path.absolute()
        if path.is_relative_to(self.job_dir):
            return self.relative(path)
        staged = self.store / self.digest(path)[:16] / path.name
        if not (staged.is_file() and staged.stat().st_size == path.stat().st_size):
            try:
                copy_file(path, staged)
            except OSError as error:
                raise StageError(f"cannot stage {path} into {staged}: {error}") from None
        self._names[staged] = path
        return self.relative(staged)

    def shader_tree(self, shaders: Path) -> Path:
        """The staged copy of a shader tree (its .glsl and .h files), as an absolute folder;
        listed, hashed and copied once per stager, so that every job of a sweep names the same
        copy (an edit during the sweep waits for the next one)."""
        shaders = shaders.absolute()
        if shaders in self._trees:
            return self._trees[shaders]
        files = sorted(
            p.relative_to(shaders)
            for p in shaders.rglob("*")
            if p.suffix in SHADER_SUFFIXES and p.is_file()
        )
        staged = self._stage_tree("shaders", shaders, files)
        self._names[staged] = shaders
        self._trees[shaders] = staged
        return staged

    def user_function(self, source: Path) -> Path:
        """The staged copy of a user's GLSL file and of every file of its own that it includes
        (vkvol's own headers, found in the shader tree, are not copied again); returns the
        staged path of `source`."""
        source = source.absolute()
        closure = include_closure(source)
        base = Path(os.path.commonpath([p.parent for p in closure]))
        files = sorted(p.relative_to(base) for p in closure)
        staged = self._stage_tree("user", base, files)
        for relative in files:
            self._names[staged / relative] = base / relative
        return staged / source.relative_to(base)

    def original_names(self, text: str) -> str:
        """`text` (a runner message) with staged paths replaced by the files they copy."""
        # Longest first, so that a file inside a staged folder is named before the folder.
        for staged, original in sorted(self._names.items(), key=lambda item: -len(str(item[0]))):
            text = text.replace(str(staged), str(original))
        return text

    # -- content ----------------------------------------------------------------------------

    def digest(self, path: Path) -> str:
        path = path.absolute()
        if path not in self._digests:
            self._digests[path] = file_digest(path)
        return self._digests[path]

    def _tree_digest(self, base: Path, files: list[Path]) -> str:
        listing = "\n".join(f"{f.as_posix()} {self.digest(base / f)}" for f in files)
        return hashlib.sha256(listing.encode("utf-8")).hexdigest()

    def _stage_tree(self, kind: str, base: Path, files: list[Path]) -> Path:
        staged = self.store / f"{kind}-{self._tree_digest(base, files)[:16]}"
        if staged.is_dir():
            return staged
        self.store.mkdir(parents=True, exist_ok=True)
        # Copied whole into a temporary folder, then renamed: a reader sees all or nothing.
        work = Path(tempfile.mkdtemp(prefix=f".{kind}-", dir=self.store))
        try:
            for relative in files:
                target = work / relative
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(base / relative, target)
            os.rename(work, staged)
        except FileExistsError:  # another job into the same folder staged it first
            shutil.rmtree(work, ignore_errors=True)
        except OSError as error:
            shutil.rmtree(work, ignore_errors=True)
            if not staged.is_dir():
                raise StageError(f"cannot stage {base} into {staged}: {error}") from None
        return staged


class InPlace(Stager):
    """Names every file where it is, as an absolute path, copying and hashing nothing: the job
    of a check that must come before staging (whether a large volume fits the device at all)."""

    def relative(self, path: Path) -> str:
        return path.absolute().as_posix()

    def data_file(self, path: Path) -> str:
        return self.relative(path)

    def shader_tree(self, shaders: Path) -> Path:
        return shaders.absolute()

    def user_function(self, source: Path) -> Path:
        return source.absolute()


def include_closure(source: Path) -> list[Path]:
    """`source` and the files of the user's own that it includes, recursively. The runner's
    includer looks in the including file's folder first, then in the include folders (vkvol's
    own headers): an include found beside the file is the user's and is followed."""
    found: list[Path] = []
    pending = [source]
    while pending:
        path = pending.pop()
        if path in found:
            continue
        found.append(path)
        if len(found) > MAX_INCLUDED_FILES:
            raise StageError(
                f"{source}: includes more than {MAX_INCLUDED_FILES} files of its own "
                "(MAX_INCLUDED_FILES); a volume function's includes should be a few files"
            )
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError as error:
            raise StageError(f"{path}: cannot read: {error.strerror or error}") from None
        for name in _INCLUDE.findall(text):
            local = (path.parent / name).absolute()
            if local.is_file():
                pending.append(Path(os.path.normpath(local)))
            # Otherwise an include directory's (vkvol's own), or missing: the runner says which.
    return found
