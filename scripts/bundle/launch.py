"""The bundle's launcher, run by its `vkvol` script with `python -I`.

On first use it unpacks the bundled wheels into `site/` beside it (or, where the bundle's folder
cannot be written, into the cache folder), checking every file against its wheel's RECORD, then
runs the vkvol CLI with the bundle's runner and shaders:

    ./vkvol render scene.toml --out DIR        the CLI
    ./vkvol --python SCRIPT [ARGS...]           a script with the bundle's packages importable

Only the standard library is used here: nothing else is importable until the wheels are unpacked.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import io
import json
import os
import runpy
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

HERE = Path(__file__).resolve().parents[1]
WHEELS = HERE / "wheels"
STAMP = ".vkvol-installed"
# The unpacked wheels' schemes that importing needs; scripts, headers and data are left out.
IMPORTED_SCHEMES = ("purelib", "platlib")


class BundleError(Exception):
    """The bundle cannot run here (wrong Python, damaged wheel, no folder to unpack into)."""


def _bundle() -> dict:
    try:
        return json.loads((HERE / "bundle.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as problem:
        raise BundleError(f"{HERE / 'bundle.json'}: cannot be read ({problem})") from None


def _check_python(bundle: dict) -> None:
    want = tuple(int(part) for part in bundle["python"].split("."))
    have = sys.version_info[:2]
    if sys.implementation.name != "cpython" or have != want:
        raise BundleError(
            f"this bundle's wheels are for CPython {bundle['python']}, and {sys.executable} is "
            f"{sys.implementation.name} {have[0]}.{have[1]}: set VKVOL_PYTHON to a CPython "
            f"{bundle['python']}"
        )


def _check_hash(content: bytes, expected: str, wheel: str, name: str) -> None:
    algorithm, _, digest = expected.partition("=")
    if algorithm not in ("sha256", "sha384", "sha512"):
        raise BundleError(f"{wheel}: {name} has a RECORD hash of unknown kind {algorithm!r}")
    actual = hashlib.new(algorithm, content).digest()
    if base64.urlsafe_b64encode(actual).rstrip(b"=").decode() != digest:
        raise BundleError(f"{wheel}: {name} does not match its RECORD hash (the bundle is damaged)")


def _unpack(wheel: Path, target: Path) -> None:
    """The importable part of `wheel` into `target`, every file checked against RECORD."""
    with zipfile.ZipFile(wheel) as archive:
        records = [
            n for n in archive.namelist() if n.count("/") == 1 and n.endswith(".dist-info/RECORD")
        ]
        if len(records) != 1:
            raise BundleError(f"{wheel.name}: has {len(records)} .dist-info/RECORD files, not 1")
        record = records[0]
        with archive.open(record) as raw:
            rows = csv.reader(io.TextIOWrapper(raw, encoding="utf-8"))
            hashes = {row[0]: row[1] for row in rows if row}
        data = record.split("/")[0].removesuffix(".dist-info") + ".data/"
        for info in archive.infolist():
            name = info.filename
            if info.is_dir():
                continue
            relative = name
            if name.startswith(data):
                scheme, _, relative = name[len(data) :].partition("/")
                if scheme not in IMPORTED_SCHEMES:
                    continue
            path = PurePosixPath(relative)
            if path.is_absolute() or ".." in path.parts or not relative:
                raise BundleError(f"{wheel.name}: {name} would unpack outside its folder")
            content = archive.read(info)
            if name != record:
                if not hashes.get(name):
                    raise BundleError(f"{wheel.name}: {name} is not in its RECORD")
                _check_hash(content, hashes[name], wheel.name, name)
            destination = target.joinpath(*path.parts)
            destination.parent.mkdir(parents=True, exist_ok=True)
            destination.write_bytes(content)
            if (info.external_attr >> 16) & 0o111:
                destination.chmod(0o755)


def _site_folder(bundle: dict) -> Path:
    """site/ beside the bundle, else (a read-only bundle) one per bundle in the cache folder."""
    if os.access(HERE, os.W_OK):
        return HERE / "site"
    cache = os.environ.get("XDG_CACHE_HOME") or (
        str(Path(os.environ["HOME"]) / ".cache") if os.environ.get("HOME") else ""
    )
    if not cache:
        raise BundleError(
            f"{HERE} cannot be written and there is no cache folder (HOME, XDG_CACHE_HOME) to "
            "unpack the bundle's wheels into"
        )
    return Path(cache) / "vkvol" / "bundles" / bundle["wheels_digest"]


def ensure_site(bundle: dict) -> Path:
    """The folder the wheels are unpacked in, unpacking them first when it is not complete. The
    unpacking goes to a temporary folder renamed into place, so an interrupted or concurrent
    first run never leaves a half-filled site."""
    site = _site_folder(bundle)
    stamp = bundle["wheels_digest"]
    marker = site / STAMP
    if marker.is_file() and marker.read_text(encoding="utf-8") == stamp:
        return site
    site.parent.mkdir(parents=True, exist_ok=True)
    temporary = Path(tempfile.mkdtemp(prefix=".site-", dir=site.parent))
    try:
        for wheel in bundle["wheels"]:
            _unpack(WHEELS / wheel, temporary)
        (temporary / STAMP).write_text(stamp, encoding="utf-8")
        if site.exists():  # an older or half-removed site: replaced whole
            stale = Path(tempfile.mkdtemp(prefix=".stale-", dir=site.parent))
            site.rename(stale / "site")
            shutil.rmtree(stale, ignore_errors=True)
        try:
            temporary.rename(site)
        except OSError:
            if not (marker.is_file() and marker.read_text(encoding="utf-8") == stamp):
                raise  # not another launcher finishing the same unpacking first
    finally:
        shutil.rmtree(temporary, ignore_errors=True)
    return site


def main() -> int:
    try:
        bundle = _bundle()
        _check_python(bundle)
        site = ensure_site(bundle)
    except (BundleError, OSError) as problem:
        print(f"vkvol bundle: error: {problem}", file=sys.stderr)
        return 1
    sys.path.insert(0, str(site))
    # The bundle's own shaders, scenes and runner, whatever the calling environment names.
    os.environ["VKVOL_ROOT"] = str(HERE / "share" / "vkvol")
    os.environ["VKVOL_RUNNER"] = str(HERE / "bin" / "vkvol-runner")
    arguments = sys.argv[1:]
    if arguments[:1] == ["--python"]:
        if len(arguments) < 2:
            print("vkvol bundle: error: --python needs a script to run", file=sys.stderr)
            return 2
        sys.argv = arguments[1:]
        sys.path.insert(0, str(Path(arguments[1]).resolve().parent))
        runpy.run_path(arguments[1], run_name="__main__")
        return 0
    from vkvol.cli import main as cli

    return cli(arguments)


if __name__ == "__main__":
    sys.exit(main())
