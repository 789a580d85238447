"""Content hashes: what a point's image (or a reference) depends on, hashed, so that a rerun
reuses what an earlier run made from the same inputs."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from ..paths import repo_root

__all__ = ["Digests", "canonical", "file_digests", "portable", "sha256"]


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def canonical(value: Any) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


class Digests:
    """sha256 of files, each read once per sweep."""

    def __init__(self) -> None:
        self._files: dict[str, str] = {}

    def file(self, path: str | Path) -> str:
        key = str(Path(path).absolute())
        if key not in self._files:
            digest = hashlib.sha256()
            try:
                with open(key, "rb") as stream:
                    for block in iter(lambda: stream.read(1 << 20), b""):
                        digest.update(block)
                self._files[key] = digest.hexdigest()
            except OSError:
                self._files[key] = "missing"  # the runner names the missing file
        return self._files[key]

    def tree(self, folder: Path, suffix: str | None = None) -> str:
        files = sorted(p for p in folder.rglob("*") if p.is_file() and suffix in (None, p.suffix))
        return sha256(canonical([[str(p.relative_to(folder)), self.file(p)] for p in files]))


def _files_of(job: dict[str, Any]) -> list[str]:
    """Every file the job's first image reads, besides the shaders folder."""
    image = job["images"][0]
    files = [t["path"] for t in job.get("textures", {}).values()]
    files += list(job.get("pictures", {}).values())
    files += list(image["shader"].get("include_map", {}).values())
    files += [image[k] for k in ("depth_image", "background_image") if k in image]
    return sorted(files)


_SHADER_SUFFIXES = (".glsl", ".h", ".inc", ".vert", ".frag", ".comp")


def file_digests(job: dict[str, Any], digests: Digests, derived: Path | None = None) -> list[str]:
    """The digests of every file the image reads, and of every shader-like file in the folder
    of a user volume function (its own `#include`s resolve there). Files under `derived`
    (baked assets, made from what the scene says) are left out."""
    files = _files_of(job)
    if derived is not None:
        files = [f for f in files if not Path(f).absolute().is_relative_to(derived.absolute())]
    found = [digests.file(path) for path in files]
    for source in job["images"][0]["shader"].get("include_map", {}).values():
        folder = Path(source).parent
        found += [
            digests.file(path)
            for path in sorted(folder.rglob("*"))
            if path.suffix in _SHADER_SUFFIXES and path.is_file()
        ]
    return found


def portable(value: Any, out: Path) -> Any:
    """`value` with the checkout's and the output folder's absolute paths made relative, so
    that moving either keeps the keys (the files' contents are hashed apart)."""
    text = json.dumps(value, sort_keys=True)
    for folder, mark in ((out.absolute(), "<out>"), (repo_root(), "<repo>")):
        text = text.replace(json.dumps(str(folder))[1:-1], mark)
    return json.loads(text)
