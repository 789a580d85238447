"""The relocatable bundle (scripts/bundle.py, docs/bundle.md), built from this checkout, unpacked
into a temporary folder and run with a cleared environment (`env -i` with a minimal PATH) on a
CPython 3.12 that is not the project's virtualenv: a render on lavapipe that matches the build
tree's bit for bit, a small scored sweep, and every binary in it loading only the bundle's and the
base system's libraries."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import numpy as np
import pytest
from support import runner as runs
from support.images import read_exr
from support.paths import REPO_ROOT, SCENES

BUNDLE_TIMEOUT_S = 600
RUN_TIMEOUT_S = 300


def _load_bundle_script():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("bundle", REPO_ROOT / "scripts" / "bundle.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bundle_script = _load_bundle_script()


def _python312() -> Path:
    """A CPython 3.12 outside the project's virtualenv: python3.12 on PATH, else pyenv's."""
    candidates = [shutil.which("python3.12")]
    candidates += sorted(
        map(str, (Path.home() / ".pyenv" / "versions").glob("3.12*/bin/python3.12"))
    )
    venv = (REPO_ROOT / ".venv").resolve()
    for candidate in candidates:
        if not candidate:
            continue
        probe = subprocess.run(
            [candidate, "-I", "-c", "import sys; print(sys.prefix, sys.version_info[:2])"],
            capture_output=True,
            text=True,
            check=False,
        )
        ours = probe.returncode == 0 and "(3, 12)" in probe.stdout
        if ours and not Path(probe.stdout.split()[0]).resolve().is_relative_to(venv):
            return Path(candidate).resolve()
    pytest.fail(
        "no CPython 3.12 here (python3.12 on PATH or ~/.pyenv/versions/3.12*): the bundle's "
        "wheels are for 3.12"
    )


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """(the archive, what scripts/bundle.py printed)."""
    dist = tmp_path_factory.mktemp("dist")
    done = subprocess.run(
        [sys.executable, str(REPO_ROOT / "scripts" / "bundle.py"), "--out", str(dist)],
        capture_output=True,
        text=True,
        timeout=BUNDLE_TIMEOUT_S,
        check=False,
    )
    assert done.returncode == 0, f"scripts/bundle.py: exit {done.returncode}\n{done.stderr}"
    (archive,) = dist.glob("vkvol-bundle-*-linux-x86_64.tar.xz")
    assert not list(dist.glob("*.partial")) and not list(dist.glob(".bundle-*"))
    return archive, done.stdout


@pytest.fixture(scope="module")
def bundle(built: tuple[Path, str], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bundle unpacked into a fresh folder: its top folder."""
    archive, _ = built
    where = tmp_path_factory.mktemp("unpacked")
    with tarfile.open(archive) as tar:
        tar.extractall(where, filter="data")
    (top,) = where.iterdir()
    return top


@pytest.fixture(scope="module")
def clean_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """`env -i` with a minimal PATH, an empty HOME and the CPython 3.12 to use."""
    home = tmp_path_factory.mktemp("home")
    return {"PATH": "/usr/bin:/bin", "HOME": str(home), "VKVOL_PYTHON": str(_python312())}


def _run(bundle: Path, env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["env", "-i", *(f"{k}={v}" for k, v in env.items()), str(bundle / "vkvol"), *args],
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=False,
        cwd=bundle.parent,
    )


def test_the_bundle_is_within_its_size_and_says_what_it_holds(
    built: tuple[Path, str], bundle: Path
) -> None:
    archive, printed = built
    assert archive.stat().st_size <= 20e6, printed
    manifest = json.loads((bundle / "bundle.json").read_text())
    assert manifest["python"] == "3.12" and manifest["platform"] == "linux-x86_64"
    kinds = {entry["kind"] for entry in manifest["contents"]}
    assert {"runner", "shared libraries", "Vulkan loader", "Python wheels"} <= kinds
    assert "lib/libvulkan.so.1" in {entry["path"] for entry in manifest["contents"]}
    # Every wheel at the version pipeline/requirements.txt pins, the pipeline's own among them.
    pins = bundle_script.pinned_versions(REPO_ROOT / "pipeline" / "requirements.txt")
    wheels = {bundle_script._wheel_key(name) for name in manifest["wheels"]}
    for package in bundle_script.PACKAGES:
        key = bundle_script._normal(package)
        assert (key, pins[key]) in wheels, package
    assert any(name.startswith("vkvol-") for name in manifest["wheels"])
    for entry in manifest["contents"]:
        assert (bundle / entry["path"]).stat().st_size == entry["bytes"], entry["path"]
    for kind in ("runner", "Python wheels", "shaders and scenes"):
        assert kind in printed


def test_no_file_names_the_machine_that_built_it(bundle: Path) -> None:
    # The golden EXRs are data: their metadata records the scene as it was rendered, volume
    # paths included, and nothing reads it back.
    built_here = [str(REPO_ROOT).encode(), str(Path(sys.prefix)).encode()]
    for path in bundle.rglob("*"):
        relative = path.relative_to(bundle)
        if path.is_file() and "site" not in relative.parts and path.suffix != ".exr":
            content = path.read_bytes()
            for needle in built_here:
                assert needle not in content, f"{relative} names {needle!r}"


def test_a_render_in_a_cleared_environment_matches_the_build_tree(
    bundle: Path, clean_env: dict[str, str], tmp_path: Path, runner: Path
) -> None:
    scene = SCENES / "fireball.toml"
    sizes = ("--set", "image.width=64", "--set", "image.height=48")
    done = _run(
        bundle,
        clean_env,
        "render",
        str(scene),
        "--out",
        str(tmp_path / "b"),
        "--validation",
        *sizes,
    )
    assert done.returncode == 0, done.stderr
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert manifest["validation"] == {"enabled": True, "messages": 0}
    assert "llvmpipe" in manifest["device"]["name"]
    here = runs.run_cli("render", str(scene), "--out", str(tmp_path / "h"), "--validation", *sizes)
    assert here.returncode == 0, here.describe()
    ours = read_exr(tmp_path / "b" / "fireball.exr")
    theirs = read_exr(tmp_path / "h" / "fireball.exr")
    assert np.array_equal(ours, theirs, equal_nan=True)


def test_a_small_sweep_is_scored_and_says_which_pictures_it_left_out(
    bundle: Path, clean_env: dict[str, str], tmp_path: Path
) -> None:
    scene = tmp_path / "gaussian-sweep.toml"
    text = (SCENES / "analytic" / "gaussian.toml").read_text()
    text = text.replace("width = 96\nheight = 72", "width = 48\nheight = 36")
    text += '\n[sweep]\nparams = { "render.steps" = [8, 64] }\nrepeat = 1\n'
    text += 'budget = { flip = 0.05 }\nreference = "closed-form"\n'
    scene.write_text(text)
    out = tmp_path / "sweep"
    done = _run(bundle, clean_env, "sweep", str(scene), "--out", str(out), "--validation")
    assert done.returncode == 0, done.stderr
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 3  # the header and two points
    report = (out / "report.md").read_text()
    assert "pareto.png" in report and "matplotlib" in report
    assert not (out / "pareto.png").exists() and not (out / "contact.png").exists()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["complete"] and len(manifest["points"]) == 2
    assert set(manifest["report"]["left_out"]) == {"pareto_png", "contact_png"}


def test_a_command_needing_a_left_out_package_names_it(
    bundle: Path, clean_env: dict[str, str], tmp_path: Path
) -> None:
    # The fireball's fp64 reference integrates Perlin noise, past what the interpreter is let
    # do without numba, which is left out.
    done = _run(
        bundle,
        clean_env,
        "reference",
        str(SCENES / "fireball.toml"),
        "--out",
        str(tmp_path / "ref"),
        "--set",
        "image.width=32",
        "--set",
        "image.height=24",
    )
    assert done.returncode == 1, done.stderr
    assert "numba" in done.stderr and "Traceback" not in done.stderr


def test_every_binary_loads_only_bundle_and_base_libraries(
    bundle: Path, clean_env: dict[str, str]
) -> None:
    assert _run(bundle, clean_env, "--version").returncode == 0  # unpacks site/
    elves = [
        path
        for path in bundle.rglob("*")
        if path.is_file() and not path.is_symlink() and bundle_script._is_elf(path)
    ]
    assert any(path.name == "vkvol-runner" for path in elves)
    assert any(path.suffix == ".so" and "site" in path.parts for path in elves)
    # The environment the entry script runs everything in: lib/ on the library path.
    env = {"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": str(bundle / "lib")}
    for path in elves:
        libraries = bundle_script.shared_libraries(path, env)
        for name, resolved in libraries.items():
            inside = resolved is not None and Path(resolved).resolve().is_relative_to(bundle)
            assert inside or name in bundle_script.BASE_LIBRARIES, (
                f"{path.relative_to(bundle)} loads {name} from {resolved}"
            )


def test_a_library_that_would_escape_the_bundle_is_refused(tmp_path: Path) -> None:
    # libpng without the libz it needs: ldd finds the system's libz, outside the stage.
    (tmp_path / "bin").mkdir()
    (tmp_path / "lib").mkdir()
    libpng = bundle_script._system_library("libpng16.so.16")
    shutil.copy2(libpng, tmp_path / "lib" / "libpng16.so.16")
    with pytest.raises(bundle_script.BundleError, match=r"libz\.so\.1 .*outside the bundle"):
        bundle_script.check_contained(tmp_path)


def test_the_wrong_python_is_refused_by_name(bundle: Path, clean_env: dict[str, str]) -> None:
    env = clean_env | {"VKVOL_PYTHON": "/usr/bin/python3"}  # Debian 12's 3.11
    done = _run(bundle, env, "--version")
    assert done.returncode == 1
    assert "CPython 3.12" in done.stderr and "VKVOL_PYTHON" in done.stderr


def test_a_script_runs_with_the_bundles_packages_and_runner(
    bundle: Path, clean_env: dict[str, str], tmp_path: Path
) -> None:
    # What bench/device.sh does with the bench scripts: `./vkvol --python SCRIPT ARGS`.
    script = tmp_path / "probe.py"
    script.write_text(
        "import json, os, sys\n"
        "import flip_evaluator, numpy, OpenEXR, pydantic, vkvol\n"
        "print(json.dumps({'argv': sys.argv, 'vkvol': vkvol.__file__, 'numpy': numpy.__file__,\n"
        "    'runner': os.environ['VKVOL_RUNNER'], 'root': os.environ['VKVOL_ROOT']}))\n"
    )
    done = _run(bundle, clean_env, "--python", str(script), "one", "two")
    assert done.returncode == 0, done.stderr
    said = json.loads(done.stdout)
    assert said["argv"] == [str(script), "one", "two"]
    for key in ("vkvol", "numpy", "runner", "root"):
        assert Path(said[key]).resolve().is_relative_to(bundle), (key, said[key])
    assert Path(said["runner"]) == bundle / "bin" / "vkvol-runner"


def test_the_runner_loads_the_bundles_vulkan_loader(
    bundle: Path, clean_env: dict[str, str]
) -> None:
    # The loader is opened with dlopen, which ldd does not show: the dynamic linker's own log.
    done = subprocess.run(
        ["env", "-i", "PATH=/usr/bin:/bin", "LD_DEBUG=libs", str(bundle / "bin" / "vkvol-runner"),
         "devices"],
        capture_output=True, text=True, timeout=RUN_TIMEOUT_S, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    loaders = [
        line.split("calling init:", 1)[1].strip()
        for line in done.stderr.splitlines()
        if "calling init:" in line and "/libvulkan.so" in line
    ]
    assert loaders, done.stderr[-2000:]
    for loader in loaders:
        assert Path(loader).resolve().is_relative_to(bundle), loader
