"""Content keys: what a point's image (or a reference) depends on, hashed, so that a rerun reuses
what an earlier run made from the same inputs. Jobs name their files by content already
(vkvol.job.stage), so a job's JSON is its own content; a scene's files are hashed apart."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from ..job.stage import Stager

__all__ = ["canonical", "scene_content", "sha256", "tree_digest"]


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def canonical(value: Any) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def _contents(value: Any, stager: Stager) -> Any:
    if isinstance(value, Path):
        return {"sha256": stager.digest(value), "name": value.name}
    if isinstance(value, dict):
        return {k: _contents(v, stager) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_contents(v, stager) for v in value]
    return value


def scene_content(dump: dict[str, Any], stager: Stager) -> Any:
    """A scene's model dump (mode "python") with every file it names replaced by the file's
    content digest, so that a key follows the files, not where they are."""
    return _contents(dump, stager)


def tree_digest(folder: Path, suffix: str, stager: Stager) -> str:
    """The digest of every `suffix` file below `folder`, by relative path."""
    files = sorted(p for p in folder.rglob(f"*{suffix}") if p.is_file())
    return sha256(canonical([[str(p.relative_to(folder)), stager.digest(p)] for p in files]))
