"""Build the relocatable bundle: dist/vkvol-bundle-VERSION-linux-x86_64.tar.xz (docs/bundle.md).

    .venv/bin/python scripts/bundle.py [--build build] [--out dist] [--max-mb 20]

It holds the stripped runner (rpath $ORIGIN/../lib), the shared libraries it needs that are not
the base system's (libc, libm, libstdc++, libgcc_s), the Vulkan loader, the shaders and example
scenes, the pipeline as a wheel with the wheels it needs for CPython 3.12 (`pip download` for
that target, cached), a launcher and one entry script, `vkvol`. The wheels are stored in the
archive uncompressed (still valid wheels: RECORD hashes the files, not the zip entries) so that
xz compresses them with everything else. Only what rendering and scoring need is bundled; the
report's pictures (matplotlib, Pillow, OpenImageIO), fp64 noise references (numba) and the
service are left out, and say so where they are asked for.

Exit status 1 with a message naming what is at fault: a missing build, a library that would
escape the bundle, a bundle over --max-mb (removed, not left half-made).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / "scripts" / "bundle"
PYTHON = "3.12"  # the CPython the GPU machines have (docs/bundle.md)
PLATFORMS = (
    "manylinux_2_28_x86_64",
    "manylinux_2_27_x86_64",
    "manylinux_2_17_x86_64",
    "manylinux2014_x86_64",
)
# The wheels rendering and scoring need (FLIP, EXR, the models), at the versions
# pipeline/requirements.txt pins: that file is the one list of versions.
PACKAGES = (
    "annotated-types",
    "flip-evaluator",
    "numpy",
    "OpenEXR",
    "pydantic",
    "pydantic_core",
    "tomli_w",
    "typing-inspection",
    "typing_extensions",
)
# Libraries every Linux system has; everything else the runner needs travels in lib/. glibc's
# libdl, libpthread and librt are parts of libc since glibc 2.34.
BASE_LIBRARIES = frozenset(
    {
        "linux-vdso.so.1",
        "ld-linux-x86-64.so.2",
        "libc.so.6",
        "libm.so.6",
        "libdl.so.2",
        "libpthread.so.0",
        "librt.so.1",
        "libstdc++.so.6",
        "libgcc_s.so.1",
    }
)
LOADER = "libvulkan.so.1"
SHARED = ("shaders", "scenes")  # the checkout's folders the pipeline reads at run time


class BundleError(Exception):
    """The bundle cannot be built as asked."""


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def pinned_versions(requirements: Path) -> dict[str, str]:
    """{normalised name: version} of every `name==version` line."""
    pins = {}
    for line in requirements.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = (part.strip() for part in line.split("==", 1))
            pins[_normal(name)] = version
    return pins


def _run(command: list[str], **kwargs: object) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)
    if done.returncode != 0:
        raise BundleError(f"{' '.join(command)} failed (exit {done.returncode}):\n{done.stderr}")
    return done


def _is_elf(path: Path) -> bool:
    with path.open("rb") as file:
        return file.read(4) == b"\x7fELF"


def shared_libraries(path: Path, env: dict[str, str] | None = None) -> dict[str, str | None]:
    """{soname: resolved path, or None when not found} of everything `path` loads (ldd, in
    `env` when given)."""
    found: dict[str, str | None] = {}
    for line in _run(["ldd", str(path)], env=env).stdout.splitlines():
        line = line.strip()
        if "=>" in line:
            name, _, rest = line.partition("=>")
            target = rest.strip().split(" (")[0].strip()
            found[name.strip()] = None if target == "not found" else target
        elif line and line != "statically linked":
            first = line.split(" (")[0].strip()
            found[Path(first).name] = first
    return found


def _system_library(soname: str) -> Path:
    for line in _run(["/sbin/ldconfig", "-p"]).stdout.splitlines():
        parts = line.strip().split(" => ")
        if len(parts) == 2 and parts[0].split(" ")[0] == soname and "x86-64" in parts[0]:
            return Path(parts[1])
    raise BundleError(f"{soname} is not installed (Debian: libvulkan1)")


def copy_libraries(stage: Path, binaries: list[Path]) -> list[str]:
    """Every library the binaries and the Vulkan loader need beyond BASE_LIBRARIES into lib/."""
    lib = stage / "lib"
    lib.mkdir()
    wanted = {LOADER: str(_system_library(LOADER))}
    for binary in [*binaries, Path(wanted[LOADER])]:
        for name, path in shared_libraries(binary).items():
            if name in BASE_LIBRARIES:
                continue
            if path is None:
                raise BundleError(f"{binary}: needs {name}, which is not found here")
            wanted.setdefault(name, path)
    # Vulkan-Hpp's loader opens libvulkan.so before libvulkan.so.1: the unversioned name must
    # find the bundle's too, not a system loader's development link.
    (lib / LOADER.removesuffix(".1")).symlink_to(LOADER)
    for name, path in sorted(wanted.items()):
        copy = lib / name
        shutil.copy2(Path(path).resolve(), copy)
        copy.chmod(0o755)
        # Each library finds its own dependencies beside it, also when ldd or the loader opens
        # it alone (DT_RPATH, as the runner's).
        _run(["patchelf", "--force-rpath", "--set-rpath", "$ORIGIN", str(copy)])
    return sorted(wanted)


def check_contained(stage: Path) -> None:
    """Every ELF file in bin/ and lib/ loads only bundle and base-system libraries."""
    for path in sorted([*(stage / "bin").iterdir(), *(stage / "lib").iterdir()]):
        if path.is_symlink() or not path.is_file() or not _is_elf(path):
            continue
        for name, resolved in shared_libraries(path).items():
            if name in BASE_LIBRARIES:
                continue
            if resolved is None or not Path(resolved).resolve().is_relative_to(stage.resolve()):
                raise BundleError(
                    f"{path.relative_to(stage)}: loads {name} from {resolved}, outside the bundle"
                )


def glibc_needed(stage: Path) -> dict[str, str]:
    """The newest GLIBC_ and GLIBCXX_ symbol versions the bundle's binaries ask for."""
    newest: dict[str, tuple[int, ...]] = {}
    for path in sorted([*(stage / "bin").iterdir(), *(stage / "lib").iterdir()]):
        if path.is_symlink() or not _is_elf(path):
            continue
        symbols = _run(["objdump", "-T", str(path)]).stdout
        for family, version in re.findall(r"\b(GLIBC|GLIBCXX)_([0-9.]+)\b", symbols):
            parsed = tuple(int(v) for v in version.split("."))
            newest[family] = max(newest.get(family, parsed), parsed)
    return {family: ".".join(map(str, v)) for family, v in sorted(newest.items())}


def _stored(source: Path, destination: Path) -> None:
    """`source` rewritten with every member stored uncompressed (names, times, modes kept)."""
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(destination, "w") as new:
        for info in old.infolist():
            copy = zipfile.ZipInfo(info.filename, date_time=info.date_time)
            copy.external_attr = info.external_attr
            copy.compress_type = zipfile.ZIP_STORED
            new.writestr(copy, old.read(info))


def _wheel_key(filename: str) -> tuple[str, str]:
    name, version = filename.split("-")[:2]
    return _normal(name), version


def download_wheels(cache: Path, pins: dict[str, str]) -> list[Path]:
    """The wheels of PACKAGES for CPython PYTHON on manylinux x86_64, from `cache` where there,
    else `pip download`ed into it."""
    cache.mkdir(parents=True, exist_ok=True)
    missing_pins = [p for p in PACKAGES if _normal(p) not in pins]
    if missing_pins:
        raise BundleError(f"pipeline/requirements.txt pins no version of {missing_pins}")
    wanted = {(_normal(p), pins[_normal(p)]): p for p in PACKAGES}

    def cached() -> dict[tuple[str, str], Path]:
        return {_wheel_key(w.name): w for w in cache.glob("*.whl")}

    absent = [f"{p}=={pins[_normal(p)]}" for key, p in wanted.items() if key not in cached()]
    if absent:
        command = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps"]
        command += ["--only-binary=:all:", "--python-version", PYTHON, "--implementation", "cp"]
        command += ["--abi", "cp" + PYTHON.replace(".", "")]
        for platform in PLATFORMS:
            command += ["--platform", platform]
        _run([*command, "--dest", str(cache), *absent])
    have = cached()
    lost = [f"{p}=={pins[_normal(p)]}" for key, p in wanted.items() if key not in have]
    if lost:
        raise BundleError(f"pip download gave no wheel for {lost}")
    return [have[key] for key in sorted(wanted)]


def build_pipeline_wheel(work: Path) -> Path:
    """The pipeline (and service) as a wheel, built from a copy of the tree so that setuptools'
    build folder does not land in the CMake build folder."""
    source = work / "source"
    source.mkdir()
    shutil.copy2(ROOT / "pyproject.toml", source)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for folder in ("pipeline", "service"):
        shutil.copytree(ROOT / folder, source / folder, ignore=ignore)
    out = work / "wheel"
    _run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation"]
        + ["--wheel-dir", str(out), str(source)]
    )
    (wheel,) = out.glob("vkvol-*.whl")
    return wheel


def _tracked(folder: str) -> list[Path]:
    done = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "-z", folder], capture_output=True, check=False
    )
    if done.returncode == 0 and done.stdout:
        return [ROOT / name for name in done.stdout.decode().split("\0") if name]
    return [p for p in (ROOT / folder).rglob("*") if p.is_file() and "__pycache__" not in p.parts]


def _commit() -> str:
    done = subprocess.run(
        ["git", "-C", str(ROOT), "describe", "--always", "--dirty", "--abbrev=12"],
        capture_output=True,
        text=True,
        check=False,
    )
    return done.stdout.strip() if done.returncode == 0 else "unknown"


def _source_date() -> int:
    if os.environ.get("SOURCE_DATE_EPOCH"):
        return int(os.environ["SOURCE_DATE_EPOCH"])
    done = subprocess.run(
        ["git", "-C", str(ROOT), "log", "-1", "--format=%ct"],
        capture_output=True,
        text=True,
        check=False,
    )
    return int(done.stdout.strip()) if done.returncode == 0 and done.stdout.strip() else 0


def _kind(relative: str) -> str:
    top = relative.split("/", 1)[0]
    if relative == f"lib/{LOADER}":
        return "Vulkan loader"
    return {
        "bin": "runner",
        "lib": "shared libraries",
        "wheels": "Python wheels",
        "share": "shaders and scenes",
    }.get(top, "launcher and manifest")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def stage_bundle(stage: Path, build: Path, wheel_cache: Path, work: Path, version: str) -> dict:
    runner = build / "runner" / "vkvol-runner"
    if not runner.is_file():
        raise BundleError(f"{runner}: no runner built (run `make build`, or give --build)")
    dynamic = _run(["readelf", "-d", str(runner)]).stdout
    if "(RPATH)" not in dynamic or "$ORIGIN/../lib" not in dynamic:
        raise BundleError(f"{runner}: not linked with the rpath $ORIGIN/../lib; rebuild it")
    (stage / "bin").mkdir(parents=True)
    _run(["strip", "--strip-all", "-o", str(stage / "bin" / "vkvol-runner"), str(runner)])
    libraries = copy_libraries(stage, [stage / "bin" / "vkvol-runner"])
    check_contained(stage)
    for folder in SHARED:
        for path in _tracked(folder):
            target = stage / "share" / "vkvol" / path.relative_to(ROOT)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, target)
    (stage / "wheels").mkdir()
    pins = pinned_versions(ROOT / "pipeline" / "requirements.txt")
    wheels = [build_pipeline_wheel(work), *download_wheels(wheel_cache, pins)]
    for wheel in wheels:
        _stored(wheel, stage / "wheels" / wheel.name)
    (stage / "libexec").mkdir()
    shutil.copy2(TEMPLATES / "launch.py", stage / "libexec" / "launch.py")
    entry = (TEMPLATES / "vkvol").read_text(encoding="utf-8")
    entry = entry.replace("@PYTHON_TUPLE@", PYTHON.replace(".", ", ")).replace("@PYTHON@", PYTHON)
    (stage / "vkvol").write_text(entry, encoding="utf-8")
    (stage / "vkvol").chmod(0o755)
    names = [w.name for w in wheels]
    digest = hashlib.sha256()
    for name in names:
        digest.update(f"{name} {_sha256(stage / 'wheels' / name)}\n".encode())
    contents = []
    links = {
        p.relative_to(stage).as_posix(): os.readlink(p) for p in stage.rglob("*") if p.is_symlink()
    }
    for path in sorted(p for p in stage.rglob("*") if p.is_file() and not p.is_symlink()):
        relative = path.relative_to(stage).as_posix()
        contents.append(
            {"path": relative, "kind": _kind(relative), "bytes": path.stat().st_size}
            | {"sha256": _sha256(path)}
        )
    return {
        "name": "vkvol",
        "version": version,
        "commit": _commit(),
        "platform": "linux-x86_64",
        "python": PYTHON,
        "needs": glibc_needed(stage),
        "libraries": libraries,
        "wheels": names,
        "wheels_digest": digest.hexdigest()[:32],
        "contents": contents,
        "links": links,
    }


def _tar_filter(mtime: int):  # type: ignore[no-untyped-def]
    def reset(info: tarfile.TarInfo) -> tarfile.TarInfo:
        info.uid = info.gid = 0
        info.uname = info.gname = ""
        info.mtime = mtime
        return info

    return reset


def write_archive(stage: Path, top: str, archive: Path) -> None:
    """stage as top/ in a reproducible tar (sorted names, fixed owner and times), through xz."""
    mtime = _source_date()
    partial = archive.with_name(archive.name + ".partial")
    with partial.open("wb") as out:
        xz = subprocess.Popen(["xz", "-9", "-T2", "-c"], stdin=subprocess.PIPE, stdout=out)
        assert xz.stdin is not None
        with tarfile.open(fileobj=xz.stdin, mode="w|", format=tarfile.PAX_FORMAT) as tar:
            for path in sorted(stage.rglob("*")):
                name = f"{top}/{path.relative_to(stage).as_posix()}"
                tar.add(path, arcname=name, recursive=False, filter=_tar_filter(mtime))
        xz.stdin.close()
        if xz.wait() != 0:
            partial.unlink(missing_ok=True)
            raise BundleError(f"xz failed (exit {xz.returncode})")
    partial.replace(archive)


def summary_lines(manifest: dict, archive: Path) -> list[str]:
    kinds: dict[str, list[int]] = {}
    for entry in manifest["contents"]:
        totals = kinds.setdefault(entry["kind"], [0, 0])
        totals[0] += 1
        totals[1] += entry["bytes"]
    lines = [f"{archive}: {archive.stat().st_size / 1e6:.2f} MB"]
    for kind, (count, size) in sorted(kinds.items(), key=lambda item: -item[1][1]):
        lines.append(f"  {kind:<22} {count:5d} files {size / 1e6:8.2f} MB unpacked")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", type=Path, default=ROOT / "build", help="the CMake build")
    parser.add_argument("--out", type=Path, default=ROOT / "dist", help="the output folder")
    parser.add_argument(
        "--wheel-cache",
        type=Path,
        default=Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        / "vkvol"
        / f"bundle-wheels-cp{PYTHON.replace('.', '')}",
        help="where downloaded wheels are kept between builds",
    )
    parser.add_argument("--max-mb", type=float, default=20.0, help="the size bound (MB)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        with tempfile.TemporaryDirectory(prefix=".bundle-", dir=args.out) as work_dir:
            work = Path(work_dir)
            project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
            version = project["project"]["version"]
            top = f"vkvol-{version}-linux-x86_64"
            stage = work / top
            manifest = stage_bundle(stage, args.build.resolve(), args.wheel_cache, work, version)
            (stage / "bundle.json").write_text(json.dumps(manifest, indent=1) + "\n")
            archive = args.out / f"vkvol-bundle-{version}-linux-x86_64.tar.xz"
            candidate = work / archive.name
            write_archive(stage, top, candidate)
            size = candidate.stat().st_size
            for line in summary_lines(manifest, candidate):
                print(line.replace(str(candidate), str(archive)))
            if size > args.max_mb * 1e6:
                raise BundleError(
                    f"the bundle is {size / 1e6:.2f} MB, over --max-mb {args.max_mb:g}; "
                    "nothing was written"
                )
            candidate.replace(archive)
    except BundleError as problem:
        print(f"bundle: error: {problem}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
