"""Artifacts by content: a file is stored once under the SHA-256 of its bytes
(`ROOT/ab/abcdef....exr`), written to a temporary name and renamed, so a task that runs twice
stores the same file once and a reader never sees half of one."""

from __future__ import annotations

import hashlib
from pathlib import Path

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
        if not (target.is_file() and target.stat().st_size == source.stat().st_size):
            target.parent.mkdir(parents=True, exist_ok=True)
            copy_file(source, target)
        return digest
