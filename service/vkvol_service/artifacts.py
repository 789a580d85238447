"""Artifacts by content: a file is stored once under the SHA-256 of its bytes
(`ROOT/ab/abcdef....exr`), written to a temporary name and renamed, so a task that runs twice
stores the same file once and a reader never sees half of one."""

from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path
from typing import Any

from vkvol.files import copy_file

__all__ = ["ArtifactStore"]


class ArtifactStore:
    def __init__(self, root: Path) -> None:
        self.root = root

    def path(self, digest: str, suffix: str) -> Path:
        return self.root / digest[:2] / f"{digest}{suffix}"

    def put(self, source: Path) -> str:
        """Store `source` (idempotent): the SHA-256 of its bytes."""
        with open(source, "rb") as file:
            digest = hashlib.file_digest(file, "sha256").hexdigest()
        target = self.path(digest, source.suffix)
        if target.is_file() and target.stat().st_size == source.stat().st_size:
            os.utime(target)  # fresh again: retention's grace keeps it until it is recorded
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            copy_file(source, target)
        return digest

    def touch(self, result: dict[str, Any]) -> None:
        """Make a render's files fresh (a cache hit about to be recorded as a task's result),
        so that retention's grace keeps them; a file already removed is left removed."""
        files = [(image[kind], f".{kind}") for image in result.get("images", [])
                 for kind in ("exr", "png")]  # fmt: skip
        if "manifest" in result:
            files.append((result["manifest"], ".json"))
        for digest, suffix in files:
            with contextlib.suppress(FileNotFoundError):
                os.utime(self.path(digest, suffix))
