"""Content-addressed assets: each named `<kind>-<16 hex of the sha256 of its inputs>.<ext>`,
made only when its file is not there yet, written atomically, and listed in `bake.json`, which
lists every scene baked into the folder under its own key."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..files import exclusive_lock, write_bytes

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
    "listing_key",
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
    manifest: dict[str, Any]  # this bake's entry in bake.json, under `key`
    assets: list[Asset] = field(default_factory=list)
    manifest_written: bool = True
    key: str = ""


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


def listing_key(entry: dict[str, Any]) -> str:
    """A scene's key in bake.json: its file and --set overrides as a command line gives them;
    a scene without a file (a render's own bake) by the digests of its assets."""
    if entry.get("scene") is None:
        digests = ",".join(asset["inputs_sha256"] for asset in entry["assets"])
        return f"<no scene file, assets {hashlib.sha256(digests.encode()).hexdigest()[:16]}>"
    return " ".join([entry["scene"], *(f"--set {o}" for o in entry.get("overrides", []))])


def _listing(path: Path, text: bytes | None) -> dict[str, Any]:
    """bake.json's content as {"version", "scenes"}; the earlier one-scene form is taken in."""
    if text is None:
        return {"version": BAKE_VERSION, "scenes": {}}
    try:
        listing = json.loads(text)
        if isinstance(listing, dict) and "scenes" not in listing and "assets" in listing:
            entry = {k: v for k, v in listing.items() if k != "version"}
            listing = {"version": BAKE_VERSION, "scenes": {listing_key(entry): entry}}
        if not isinstance(listing, dict) or not isinstance(listing.get("scenes"), dict):
            raise ValueError("it has no table of scenes")
    except (ValueError, KeyError, TypeError) as error:
        raise BakeError(
            f"{path}: not a bake.json listing ({error}); move it away to bake into this folder"
        ) from None
    return listing


def write_manifest(baker: Baker, fields: dict[str, Any]) -> tuple[Path, dict[str, Any], bool, str]:
    """This bake's entry (`fields` and the baker's assets) merged into `bake.json` under its key,
    the other scenes' entries kept. Merged under the folder's lock (two bakes at once both land)
    and written atomically, only when the content changes (a second bake of the same scene
    touches no file). Returns its path, the entry, whether it was written and the key."""
    entry: dict[str, Any] = {**fields, "assets": [asset.entry for asset in baker.assets]}
    key = listing_key(entry)
    path = baker.out_dir / MANIFEST_NAME
    with exclusive_lock(baker.out_dir):
        try:
            old = path.read_bytes()
        except FileNotFoundError:
            old = None
        listing = _listing(path, old)
        listing["scenes"][key] = entry
        listing["version"] = BAKE_VERSION
        text = (json.dumps(listing, indent=2, allow_nan=False) + "\n").encode("utf-8")
        if text != old:
            write_bytes(path, text)
    return path, entry, text != old, key
