"""The formats with heavy libraries live in the runner's modules, loaded only when a job names
such a file: vkvol-openvdb.so (OpenVDB grids) and vkvol-oiio.so (3D TIFF, pictures other than
EXR). A runner installed without them still renders raw volumes over EXR pictures, and names the
file and the missing module for the others; a runner with them maps a module's libraries for
those jobs alone (OpenVDB's for a grid, never OpenImageIO's), reads a PNG picture as OpenImageIO
reads it, and renders a grid as its voxels given raw. A module of another build, or a library
that is not a module, is refused by name."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import tifffile
from PIL import Image
from support.images import write_exr
from support.jobs import image_spec, job_of, kind_id
from support.runner import assert_runner_error, render_job, render_job_failing, run_runner
from support.volumes import write_vdb_grid

W, H = 40, 30
OIIO_LIBRARY = "libOpenImageIO"
OPENVDB_LIBRARY = "libopenvdb"


@pytest.fixture
def bare_runner(runner: Path, tmp_path: Path) -> Path:
    """A copy of the runner alone in a folder: installed without the module."""
    folder = tmp_path / "bare"
    folder.mkdir()
    copy = folder / "vkvol-runner"
    shutil.copy2(runner, copy)
    return copy


def loaded_libraries(stderr: str) -> list[str]:
    """The shared libraries the dynamic loader mapped, from its LD_DEBUG=files report."""
    return [
        line.split("file=", 1)[1].split()[0]
        for line in stderr.splitlines()
        if "file=" in line and "generating link map" in line
    ]


def over_background(name: str, background: Path) -> dict:
    spec = image_spec(
        name,
        width=W,
        height=H,
        render={"steps": 32, "mode": "emission-absorption"},
        background_image=str(background),
    )
    spec["volume"]["color"] = [0.9, 0.5, 0.2]
    spec["shader"]["defines"]["VKVOL_FEATURE_BACKGROUND_IMAGE"] = "1"
    return spec


def test_without_the_module_its_formats_are_refused_naming_the_file(
    bare_runner: Path, volume_files: Path
) -> None:
    for name, library, module in (
        ("v.vdb", "OpenVDB", "vkvol-openvdb.so"),
        ("v.tif", "OpenImageIO", "vkvol-oiio.so"),
    ):
        info = run_runner("volume-info", volume_files / name, runner=bare_runner)
        assert_runner_error(
            info,
            2,
            f"{volume_files / name}: this format is read through {library}",
            f"{module} is not installed (looked for {bare_runner.parent / module}",
            "give the volume as a .raw file",
        )
    raw = run_runner(
        "volume-info", volume_files / "v.raw", "--dims", 4, 3, 2, "--type", "u8",
        runner=bare_runner,
    )  # fmt: skip
    assert raw.returncode == 0, raw.describe()
    assert json.loads(raw.stdout)["dims"] == [4, 3, 2]


def test_a_png_picture_is_read_through_the_module_and_an_exr_without_it(
    runner: Path, bare_runner: Path, tmp_path: Path
) -> None:
    codes = np.random.default_rng(3).integers(0, 256, size=(H, W, 3), dtype=np.uint8)
    png = tmp_path / "background.png"
    Image.fromarray(codes, "RGB").save(png)
    # The same picture as OpenImageIO reads the PNG: its codes over 255, alpha 1.
    exr = tmp_path / "background.exr"
    write_exr(exr, np.dstack([codes / 255.0, np.ones((H, W))]).astype(np.float32))

    from_exr = render_job(job_of(over_background("exr", exr)), tmp_path / "e", runner=bare_runner)
    refused = render_job_failing(job_of(over_background("png", png)), tmp_path / "b",
                                 runner=bare_runner)  # fmt: skip
    assert_runner_error(refused, 2, f"{png}: this format is read through OpenImageIO",
                        "vkvol-oiio.so is not installed")  # fmt: skip
    from_png = render_job(job_of(over_background("png", png)), tmp_path / "p", runner=runner)
    np.testing.assert_allclose(
        from_png.all_pixels()["png"], from_exr.all_pixels()["exr"], rtol=0, atol=1e-6
    )


def test_a_modules_libraries_are_mapped_only_for_a_job_that_needs_them(
    runner: Path, volume_files: Path, tmp_path: Path
) -> None:
    debug = {"LD_DEBUG": "files"}
    version = run_runner("--version", runner=runner, env=debug)
    assert version.returncode == 0, version.describe()
    opened = loaded_libraries(version.stderr)
    assert opened, "LD_DEBUG reported nothing: the check below would pass vacuously"
    assert not [name for name in opened if OIIO_LIBRARY in name or OPENVDB_LIBRARY in name]
    assert len(opened) < 30, f"{len(opened)} libraries at start-up: {opened}"

    raw = run_runner(
        "volume-info", volume_files / "v.raw", "--dims", 4, 3, 2, "--type", "u8",
        runner=runner, env=debug,
    )  # fmt: skip
    assert raw.returncode == 0, raw.describe()
    assert not [name for name in loaded_libraries(raw.stderr) if "vkvol-" in name]

    vdb = run_runner("volume-info", volume_files / "v.vdb", runner=runner, env=debug)
    assert vdb.returncode == 0, vdb.describe()
    lazily = loaded_libraries(vdb.stderr)
    assert [name for name in lazily if name.endswith("vkvol-openvdb.so")], lazily
    assert [name for name in lazily if OPENVDB_LIBRARY in name], lazily
    assert not [name for name in lazily if OIIO_LIBRARY in name], lazily
    assert len(lazily) < 50, f"{len(lazily)} libraries for an OpenVDB grid: {lazily}"

    tiff = run_runner("volume-info", volume_files / "v.tif", runner=runner, env=debug)
    assert tiff.returncode == 0, tiff.describe()
    assert [name for name in loaded_libraries(tiff.stderr) if OIIO_LIBRARY in name]


def test_a_vdb_renders_as_its_voxels_given_raw(
    runner: Path, volume_files: Path, tmp_path: Path
) -> None:
    voxels = tmp_path / "v.f32"
    info = run_runner("volume-info", volume_files / "v.vdb", "--f32", voxels, runner=runner)
    assert info.returncode == 0, info.describe()
    described = json.loads(info.stdout)
    bounds = described["world_bounds"]

    def image(name: str, texture: str) -> dict:
        spec = image_spec(
            name,
            kind=kind_id("texture"),
            width=W,
            height=H,
            camera={"eye": [0.7, 0.9, 3.0], "target": [0, 0, 0], "fov_y_deg": 45.0},
            volume={"bounds_min": bounds[0], "bounds_max": bounds[1], "density": 2.0,
                    "texture": texture},
            render={"steps": 96, "mode": "absorption"},
        )  # fmt: skip
        return spec

    job = job_of(
        image("vdb", "grid"),
        image("raw", "voxels"),
        textures={
            "grid": {"path": str(volume_files / "v.vdb")},
            "voxels": {"path": str(voxels.rename(voxels.with_suffix(".raw"))),
                       "dims": described["dims"], "type": "f32"},
        },
    )  # fmt: skip
    pixels = render_job(job, tmp_path / "r", runner=runner).all_pixels()
    assert np.array_equal(pixels["vdb"], pixels["raw"])
    assert pixels["vdb"][..., 3].max() > 0.1, "the grid is in view"


def test_a_grid_too_large_to_hold_is_refused_before_it_is_made(
    runner: Path, tmp_path: Path
) -> None:
    # One active tile value over 2048^3 voxels: a file of a few kB that would be 32 GiB dense.
    huge = tmp_path / "huge.vdb"
    script = (
        "import sys, pyopenvdb as vdb\n"
        "grid = vdb.FloatGrid()\n"
        "grid.name = 'density'\n"
        "grid.fill((0, 0, 0), (2047, 2047, 2047), 1.0, True)\n"
        "vdb.write(sys.argv[1], grids=[grid])\n"
    )
    subprocess.run(["/usr/bin/python3", "-c", script, str(huge)], check=True)
    assert huge.stat().st_size < 1 << 20
    info = run_runner("volume-info", huge, runner=runner)
    assert_runner_error(
        info, 2, f"{huge}: grid density spans 2049x2049x2049 voxels; at most 1073741824 in all"
    )


STRANGER_MODULE = """
struct Entry { const char* abi; const void* load_volume; const void* read_picture; };
static const Entry module{ABI, nullptr, nullptr};
extern "C" __attribute__((visibility("default"))) const Entry* vkvol_format_module_entry() {
  return &module;
}
"""


def test_a_module_of_another_build_or_none_at_all_is_refused_by_name(
    runner: Path, volume_files: Path, tmp_path: Path
) -> None:
    # Compiled here: a module with another build's ABI (the headers' hash differs), and a shared
    # library without the entry point.
    stranger, plain = tmp_path / "stranger.so", tmp_path / "plain.so"
    (tmp_path / "stranger.cpp").write_text(STRANGER_MODULE, encoding="utf-8")
    (tmp_path / "plain.cpp").write_text("int vkvol_something_else() { return 1; }\n")
    compile_ = ["c++", "-shared", "-fPIC", "-o"]
    abi = '-DABI="0123456789abcdef"'
    subprocess.run([*compile_, str(stranger), abi, str(tmp_path / "stranger.cpp")], check=True)
    subprocess.run([*compile_, str(plain), str(tmp_path / "plain.cpp")], check=True)
    vdb = volume_files / "v.vdb"
    other = run_runner(
        "volume-info", vdb, runner=runner, env={"VKVOL_OPENVDB_MODULE": str(stranger)}
    )
    assert_runner_error(
        other,
        2,
        f"{vdb}: this format is read through OpenVDB",
        f"{stranger} was built for another runner (module ABI 0123456789abcdef, this runner's ",
        "rebuild both together",
    )
    none = run_runner("volume-info", vdb, runner=runner, env={"VKVOL_OPENVDB_MODULE": str(plain)})
    assert_runner_error(none, 2, f"{plain} is not a vkvol format module (no entry point)")


def test_a_voxel_that_is_not_finite_is_refused_in_every_format(
    runner: Path, tmp_path: Path
) -> None:
    # The same check in the core (raw f32) and in each module (a TIFF stack, an OpenVDB grid).
    values = np.full((2, 3, 4), 0.5, np.float32)
    values[1, 2, 3] = np.nan  # the last voxel, x fastest: index 23
    values.tofile(tmp_path / "v.raw")
    raw = run_runner(
        "volume-info", tmp_path / "v.raw", "--dims", 4, 3, 2, "--type", "f32", runner=runner
    )
    assert_runner_error(raw, 2, f"{tmp_path / 'v.raw'}: voxel 23 is not a finite number")
    tiff_values = np.where(np.isnan(values), np.inf, values).astype(np.float32)
    tifffile.imwrite(tmp_path / "v.tif", tiff_values, photometric="minisblack")
    tiff = run_runner("volume-info", tmp_path / "v.tif", runner=runner)
    assert_runner_error(tiff, 2, f"{tmp_path / 'v.tif'}: voxel 23 is not a finite number")
    grid = np.full((8, 8, 8), 0.5, np.float32)  # [i, j, k]: one leaf node
    grid[1, 0, 0] = np.inf  # voxel x = 1 of the first row
    write_vdb_grid(tmp_path / "v.vdb", grid, (0, 0, 0), np.eye(4).tolist())
    vdb = run_runner("volume-info", tmp_path / "v.vdb", runner=runner)
    assert_runner_error(vdb, 2, f"{tmp_path / 'v.vdb'}: voxel 1 is not a finite number")
