"""Content-addressed assets: each named `<kind>-<16 hex of the sha256 of its inputs>.<ext>`,
made only when its file is not there yet, written atomically, and listed in `bake.json`."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..files import write_bytes

__all__ = [
    "BAKE_VERSION",
    "MANIFEST_NAME",
    "Asset",
    "BakeError",
    "BakeResult",
    "Baker",
    "asset_digest",
    "asset_file_name",
    "file_sha256",
]

# Part of every asset's hash: bump it when an asset's computation changes, so that old files
# are not taken for new ones.
BAKE_VERSION = 1
MANIFEST_NAME = "bake.json"


class BakeError(Exception):
    """An asset that cannot be baked (a bad parameter, an unreadable volume file)."""


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def asset_digest(kind: str, inputs: dict[str, Any]) -> str:
    """The sha256 (hex) of an asset's kind, the bake version and its inputs and parameters."""
    text = _canonical({"kind": kind, "bake_version": BAKE_VERSION, "inputs": inputs})
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def asset_file_name(kind: str, digest: str, ext: str = "raw") -> str:
    return f"{kind}-{digest[:16]}.{ext}"


def file_sha256(path: Path) -> str:
    with open(path, "rb") as file:
        return hashlib.file_digest(file, "sha256").hexdigest()


@dataclass
class Asset:
    kind: str
    file: str
    digest: str
    cached: bool
    entry: dict[str, Any]


@dataclass
class BakeResult:
    out_dir: Path
    manifest_path: Path
    manifest: dict[str, Any]
    assets: list[Asset] = field(default_factory=list)
    manifest_written: bool = True


Report = Callable[[Asset], None]


class Baker:
    def __init__(self, out_dir: Path, report: Report | None) -> None:
        self.out_dir = out_dir
        self.report = report
        self.assets: list[Asset] = []

    def record(
        self, kind: str, digest: str, cached: bool, entry: dict[str, Any], ext: str = "raw"
    ) -> Asset:
        name = asset_file_name(kind, digest, ext)
        full = {"kind": kind, "file": name, **entry, "inputs_sha256": digest}
        asset = Asset(kind, name, digest, cached, full)
        self.assets.append(asset)
        if self.report is not None:
            self.report(asset)
        return asset

    def is_made(self, name: str, expected_bytes: int | None) -> bool:
        """Whether the asset's file exists (with the right size, which an atomic write always
        leaves; a file of another size is made again; None: any size, for compressed files)."""
        path = self.out_dir / name
        return path.is_file() and (expected_bytes is None or path.stat().st_size == expected_bytes)

    def add(
        self,
        kind: str,
        inputs: dict[str, Any],
        entry: dict[str, Any],
        make: Callable[[Path], None],
        expected_bytes: int | None,
        ext: str = "raw",
    ) -> Asset:
        """The asset of `kind` made from `inputs`: `make(path)` writes it (atomically) unless its
        file exists already. The same asset asked for twice is listed once."""
        digest = asset_digest(kind, inputs)
        for asset in self.assets:
            if asset.kind == kind and asset.digest == digest:
                return asset
        name = asset_file_name(kind, digest, ext)
        cached = self.is_made(name, expected_bytes)
        if not cached:
            make(self.out_dir / name)
        return self.record(kind, digest, cached, entry, ext)


def write_manifest(baker: Baker, fields: dict[str, Any]) -> tuple[Path, dict[str, Any], bool]:
    """`bake.json` of the baker's assets and `fields`, written only when its content changes
    (so that a second bake of the same scene touches no file). Returns its path, its content
    and whether it was written."""
    manifest: dict[str, Any] = {**fields, "assets": [asset.entry for asset in baker.assets]}
    text = (json.dumps(manifest, indent=2, allow_nan=False) + "\n").encode("utf-8")
    path = baker.out_dir / MANIFEST_NAME
    try:
        unchanged = path.read_bytes() == text
    except OSError:
        unchanged = False
    if not unchanged:
        write_bytes(path, text)
    return path, manifest, not unchanged
