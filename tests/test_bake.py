"""`vkvol bake`: the fp64 Improved Noise reference and its tileable texture, volume gradients,
the max-density grid, content addressing (same inputs, same names, nothing recomputed) and the
command end to end on the smoke scene."""

from __future__ import annotations

import json
import re
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support import REPO_ROOT, SCENES, run_cli
from vkvol.bake import (
    MANIFEST_NAME,
    MAX_GRID_BLOCK,
    NOISE_CELLS,
    NOISE_SIZE,
    BakeError,
    BakeResult,
    asset_digest,
    asset_file_name,
    bake_scene,
    gradients,
    max_grid,
    noise_coordinates,
    noise_texture,
)
from vkvol.cpu.noise import improved_noise
from vkvol.interface import InterfaceError, perlin_permutation
from vkvol.lut import bake_gradient
from vkvol.scene import load_scene, parse_scene

SMOKE = SCENES / "smoke-texture.toml"
ASSET_NAME = re.compile(r"(ramp|volume|gradient|maxgrid|noise)-[0-9a-f]{16}\.raw")

# ---------------------------------------------------------------------------------------------
# Improved Noise


def test_permutation_is_read_from_the_shader_header() -> None:
    perm = np.array(perlin_permutation())
    assert perm.shape == (256,) and sorted(perm.tolist()) == list(range(256))
    assert perm[:4].tolist() == [151, 160, 137, 91]  # Perlin's table starts so
    header = (REPO_ROOT / "shaders" / "include" / "perlin_permutation.h").read_text()
    assert ", ".join(map(str, perm[:16].tolist())) in header


def test_permutation_parser_follows_the_macro(tmp_path: Path) -> None:
    header = tmp_path / "shaders" / "include" / "perlin_permutation.h"
    header.parent.mkdir(parents=True)
    values = list(range(255, -1, -1))
    rows = [", ".join(map(str, values[i : i + 100])) for i in range(0, 256, 100)]
    header.write_text(
        "// 2 numbers in a comment\n#define VKVOL_PERLIN_PERMUTATION \\\n"
        + ", \\\n".join(rows)
        + "\n#define OTHER 1, 2, 3\n"
    )
    assert list(perlin_permutation(tmp_path)) == values
    header.write_text("#define VKVOL_PERLIN_PERMUTATION 1, 2, 3\n")
    with pytest.raises(InterfaceError, match="not a permutation of 0..255"):
        perlin_permutation(tmp_path)
    header.write_text("// nothing\n")
    with pytest.raises(InterfaceError, match="no #define VKVOL_PERLIN_PERMUTATION"):
        perlin_permutation(tmp_path)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((3.14, 42.0, 7.0), 0.13691995878400012),
        ((-4.2, 10.0, 6.0), 0.14208000000000043),
        ((1.4142, 1.2589, 2.718), -0.1724566381498836),
    ],
)
def test_reference_values(point: tuple[float, float, float], expected: float) -> None:
    assert abs(float(improved_noise(*point)) - expected) <= 1e-12


def test_noise_is_vectorised_and_zero_on_the_lattice() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-300, 300, size=(3, 1000))
    values = improved_noise(*points)
    assert values.shape == (1000,) and values.dtype == np.float64
    one_by_one = [float(improved_noise(*p)) for p in points.T[:20]]
    np.testing.assert_array_equal(values[:20], one_by_one)
    assert np.abs(values).max() <= 1.1 and values.std() > 0.1
    lattice = rng.integers(-500, 500, size=(3, 50)).astype(np.float64)
    np.testing.assert_array_equal(improved_noise(*lattice), 0.0)
    # The full period is the reference noise, which repeats every 256 cells.
    np.testing.assert_array_equal(improved_noise(*points, period=256), values)
    np.testing.assert_allclose(improved_noise(*(points + 256.0)), values, rtol=0, atol=1e-12)


@pytest.mark.parametrize("period", [1, 4, 8, 16, 64])
def test_periodic_noise_repeats(period: int) -> None:
    rng = np.random.default_rng(period)
    x, y, z = rng.uniform(-20, 20, size=(3, 2000))
    base = improved_noise(x, y, z, period)
    for shifted in [(x + period, y, z), (x, y - period, z), (x, y, z + 3 * period)]:
        np.testing.assert_allclose(improved_noise(*shifted, period), base, rtol=0, atol=1e-12)
    if period < 256:
        assert not np.allclose(base, improved_noise(x, y, z)), "a shorter period is other noise"


def test_noise_texture_tiles() -> None:
    texture = noise_texture()
    assert texture.shape == (NOISE_SIZE,) * 3 and texture.dtype == np.float32
    assert (NOISE_SIZE, NOISE_CELLS) == (64, 8)
    assert texture.std() > 0.1 and np.abs(texture).max() <= 1.1
    c = noise_coordinates()
    np.testing.assert_array_equal(c, (np.arange(64) + 0.5) * 8 / 64)
    # The voxel after the last one, at x + P, is the first voxel again, exactly in fp64: the
    # texture's opposite faces continue each other, on each axis.
    past = c[-1] + (c[1] - c[0])
    assert past == c[0] + NOISE_CELLS
    first = texture.astype(np.float64)
    for axis in range(3):
        grid = list(np.meshgrid(c, c, c, indexing="ij"))  # z, y, x coordinates
        face0 = [np.take(g, [0], axis=axis) for g in grid]
        beyond = list(face0)
        beyond[axis] = np.full_like(face0[axis], past)
        at_face = improved_noise(face0[2], face0[1], face0[0], NOISE_CELLS)
        np.testing.assert_array_equal(
            improved_noise(beyond[2], beyond[1], beyond[0], NOISE_CELLS), at_face
        )
        np.testing.assert_array_equal(at_face.astype(np.float32), np.take(texture, [0], axis))
        # Across the seam the noise moves no more than between any two neighbours inside.
        seam = np.abs(np.take(first, [-1], axis) - np.take(first, [0], axis)).max()
        inside = np.abs(np.diff(first, axis=axis)).max()
        assert seam <= inside * (1 + 1e-6)


def test_noise_cells_is_a_parameter() -> None:
    assert not np.array_equal(noise_texture(cells=4), noise_texture(cells=8))
    small = noise_texture(size=16, cells=4)
    assert small.shape == (16, 16, 16)
    for cells in (0, 3, 12, 128):
        with pytest.raises(BakeError, match="divisor of 256"):
            noise_texture(cells=cells)


# ---------------------------------------------------------------------------------------------
# Gradients and the max grid


def test_gradients_of_a_linear_ramp_are_exact() -> None:
    dims = (7, 6, 5)  # x, y, z
    k, j, i = np.meshgrid(*(np.arange(n) for n in dims[::-1]), indexing="ij")
    values = (2.0 * i + 3.0 * j - 1.0 * k + 100.0).astype(np.float32)  # shape (z, y, x)
    voxel = (0.25, 0.5, 2.0)
    g = gradients(values, voxel)
    assert g.shape == (5, 6, 7, 3) and g.dtype == np.float32
    expected = np.array([2.0 / 0.25, 3.0 / 0.5, -1.0 / 2.0], dtype=np.float32)
    np.testing.assert_array_equal(g[1:-1, 1:-1, 1:-1], np.broadcast_to(expected, (3, 4, 5, 3)))
    np.testing.assert_array_equal(g, np.broadcast_to(expected, g.shape))  # one-sided: exact too
    # x fastest, 3 floats per voxel: voxel (x=1, y=0, z=0) is bytes 12..24.
    assert np.frombuffer(g.tobytes()[12:24], dtype="<f4").tolist() == expected.tolist()


def test_gradients_are_central_inside_and_one_sided_on_the_faces() -> None:
    x = np.arange(6, dtype=np.float64)
    values = np.broadcast_to(x**2, (2, 3, 6)).astype(np.float32)
    g = gradients(values, (1.0, 1.0, 1.0))
    np.testing.assert_array_equal(g[0, 0, :, 0], [1.0, 2.0, 4.0, 6.0, 8.0, 9.0])
    np.testing.assert_array_equal(g[..., 1:], 0.0)
    flat = gradients(np.ones((1, 1, 4), np.float32), (1.0, 1.0, 1.0))
    np.testing.assert_array_equal(flat, 0.0)  # a single-voxel axis has no gradient


def brute_force_max_grid(values: np.ndarray, block: int, apron: int) -> np.ndarray:
    shape = [-(-n // block) for n in values.shape]
    out = np.empty(shape, dtype=np.float32)
    for index in np.ndindex(*shape):
        window = tuple(
            slice(max(0, b * block - apron), min(n, (b + 1) * block + apron))
            for b, n in zip(index, values.shape, strict=True)
        )
        out[index] = values[window].max()
    return out


def test_max_grid_of_a_spike() -> None:
    values = np.zeros((16, 16, 20), np.float32)  # z, y, x: 2 x 2 x 3 blocks, the last partial
    values[4, 8, 7] = 5.0  # z block 0 only; y voxel 8 is in block 1 and block 0's apron;
    grid = max_grid(values)  # x voxel 7 is in block 0 and block 1's apron
    assert grid.shape == (2, 2, 3) and grid.dtype == np.float32
    expected = np.zeros((2, 2, 3), np.float32)
    expected[0, 0:2, 0:2] = 5.0
    np.testing.assert_array_equal(grid, expected)
    values[:] = 0
    values[15, 15, 19] = 1.0  # the far corner, in the partial block
    expected[:] = 0
    expected[1, 1, 2] = 1.0
    np.testing.assert_array_equal(max_grid(values), expected)
    assert max_grid(values, apron=0).shape == (2, 2, 3)


@pytest.mark.parametrize(("block", "apron"), [(8, 1), (8, 0), (4, 2), (5, 1)])
def test_max_grid_matches_brute_force(block: int, apron: int) -> None:
    values = np.random.default_rng(block + apron).random((9, 13, 19), dtype=np.float32)
    np.testing.assert_array_equal(
        max_grid(values, block, apron), brute_force_max_grid(values, block, apron)
    )


# ---------------------------------------------------------------------------------------------
# Baking scenes: content addressing


def texture_scene(tmp_path: Path, values: np.ndarray, **volume: Any) -> Any:
    raw = tmp_path / "v.raw"
    values.astype("<f4").tofile(raw)
    entry = {
        "kind": "texture",
        "file": str(raw),
        "dims": list(values.shape[::-1]),
        "type": "f32",
        "bounds": [[-1, -1, -1], [1, 1, 1]],
        "density": 2.0,
        **volume,
    }
    return parse_scene(
        {
            "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
            "image": {"width": 8, "height": 8},
            "volume": entry,
        }
    )


def snapshot(folder: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}


def files_of(result: BakeResult) -> dict[str, str]:
    return {asset.kind: asset.file for asset in result.assets}


def test_bake_is_content_addressed(runner: Path, tmp_path: Path) -> None:
    values = np.random.default_rng(0).random((12, 10, 9), dtype=np.float32)
    ramp = [[0, 0, 0, 0, 0], [1, 1, 0.5, 0.25, 1]]
    out = tmp_path / "out"
    first = bake_scene(texture_scene(tmp_path, values, ramp=ramp), out, runner=runner)
    assert [a.kind for a in first.assets] == ["ramp", "volume", "gradient", "maxgrid"]
    assert not any(a.cached for a in first.assets) and first.manifest_written
    assert all(ASSET_NAME.fullmatch(a.file) for a in first.assets)
    for asset in first.assets:
        assert asset.file == asset_file_name(asset.kind, asset.digest)
    before = snapshot(out)
    assert sorted(before) == sorted([*files_of(first).values(), MANIFEST_NAME]), "no temporaries"
    time.sleep(0.01)

    again = bake_scene(texture_scene(tmp_path, values, ramp=ramp), out, runner=runner)
    assert files_of(again) == files_of(first)
    assert all(a.cached for a in again.assets) and not again.manifest_written
    assert snapshot(out) == before, "nothing rewritten"
    assert again.manifest == first.manifest

    # A render-time parameter (density) is no input of any asset.
    denser = bake_scene(texture_scene(tmp_path, values, ramp=ramp, density=9.0), out, runner=runner)
    assert files_of(denser) == files_of(first)
    # Other bounds: other gradients (world units), the same voxels and max grid.
    wider = bake_scene(
        texture_scene(tmp_path, values, ramp=ramp, bounds=[[-2, -1, -1], [2, 1, 1]]),
        out,
        runner=runner,
    )
    changed = {k for k in files_of(first) if files_of(wider)[k] != files_of(first)[k]}
    assert changed == {"gradient"}
    # Other voxels: everything but the ramp; another ramp: only the ramp.
    other = bake_scene(texture_scene(tmp_path, values * 0.5, ramp=ramp), out, runner=runner)
    changed = {k for k in files_of(first) if files_of(other)[k] != files_of(first)[k]}
    assert changed == {"volume", "gradient", "maxgrid"}
    recoloured = bake_scene(
        texture_scene(tmp_path, values, ramp=[[0, 0, 0, 0, 0], [1, 1, 1, 1, 1]]), out, runner=runner
    )
    changed = {k for k in files_of(first) if files_of(recoloured)[k] != files_of(first)[k]}
    assert changed == {"ramp"}


def test_baked_assets_hold_what_bake_json_says(runner: Path, tmp_path: Path) -> None:
    values = np.random.default_rng(1).random((12, 10, 9), dtype=np.float32)
    ramp = [[0, 0, 0, 0, 0], [0.5, 2, 1, 0, 0.5], [1, 1, 1, 1, 1]]
    scene = texture_scene(tmp_path, values, ramp=ramp)
    out = tmp_path / "out"
    result = bake_scene(scene, out, runner=runner)
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest == result.manifest
    entries = {entry["kind"]: entry for entry in manifest["assets"]}

    def load(kind: str) -> np.ndarray:
        entry = entries[kind]
        assert entry["dtype"] == "f32" and ASSET_NAME.fullmatch(entry["file"])
        data = np.fromfile(out / entry["file"], dtype="<f4")
        shape = [*entry["dims"][::-1], entry["channels"]]
        return data.reshape(shape)

    np.testing.assert_array_equal(load("ramp")[..., :], bake_gradient(ramp).astype(np.float32))
    assert entries["ramp"]["dims"] == [256] and entries["ramp"]["from"]["stops"] == ramp
    np.testing.assert_array_equal(load("volume")[..., 0], values)
    assert entries["volume"]["dims"] == [9, 10, 12]
    assert entries["volume"]["voxel_size"] == [2 / 9, 2 / 10, 2 / 12]
    assert entries["volume"]["from"]["file"] == str(tmp_path / "v.raw")
    np.testing.assert_array_equal(load("gradient"), gradients(values, [2 / 9, 2 / 10, 2 / 12]))
    assert entries["gradient"]["from"]["volume"] == entries["volume"]["file"]
    np.testing.assert_array_equal(load("maxgrid")[..., 0], max_grid(values))
    assert entries["maxgrid"]["dims"] == [2, 2, 2]
    assert (entries["maxgrid"]["from"]["block"], entries["maxgrid"]["from"]["apron"]) == (8, 1)
    for entry in manifest["assets"]:
        assert entry["inputs_sha256"].startswith(entry["file"].split("-")[1][:16])


def test_u8_voxels_are_baked_as_the_runner_reads_them(runner: Path, tmp_path: Path) -> None:
    result = bake_scene(load_scene(SMOKE), tmp_path, runner=runner)
    volume = next(a for a in result.assets if a.kind == "volume")
    baked = np.fromfile(tmp_path / volume.file, dtype="<f4")
    source = np.fromfile(SCENES / "data" / "smoke64.raw", dtype=np.uint8)
    np.testing.assert_allclose(baked, source / 255.0, rtol=0, atol=1e-7)


def test_openvdb_volumes_bake_with_their_world_bounds(runner: Path, tmp_path: Path) -> None:
    vdb = tmp_path / "sphere.vdb"
    writer = REPO_ROOT / "tests" / "tools" / "write_fog_sphere_vdb.py"
    subprocess.run(["/usr/bin/python3", str(writer), str(vdb), "16", "0.8"], check=True)
    info = json.loads(
        subprocess.run(
            [str(runner), "volume-info", str(vdb)], capture_output=True, text=True, check=True
        ).stdout
    )
    scene = parse_scene(
        {
            "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
            "image": {"width": 8, "height": 8},
            "volume": {"kind": "texture", "file": str(vdb), "density": 1.0},
        }
    )
    result = bake_scene(scene, tmp_path / "out", runner=runner)
    volume, gradient, _ = (asset.entry for asset in result.assets)
    assert volume["dims"] == info["dims"] and volume["bounds"] == info["world_bounds"]
    assert volume["from"]["description"] == "openvdb grid density"
    size = np.subtract(info["world_bounds"][1], info["world_bounds"][0]) / info["dims"]
    np.testing.assert_allclose(gradient["from"]["voxel_size"], size, rtol=1e-15)
    voxels = np.fromfile(tmp_path / "out" / volume["file"], dtype="<f4")
    assert voxels.size == np.prod(info["dims"]) and 0.0 <= voxels.min() < voxels.max() <= 1.0


def test_fireball_bakes_its_gradient_ramp(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "fireball.toml")
    result = bake_scene(scene, tmp_path)
    (asset,) = result.assets
    assert asset.kind == "ramp" and asset.entry["from"]["key"] == "volume.gradient"
    data = np.fromfile(tmp_path / asset.file, dtype="<f4").reshape(256, 4)
    np.testing.assert_array_equal(data, bake_gradient(scene.volume.gradient).astype(np.float32))


def test_noise_only_when_asked(tmp_path: Path) -> None:
    box = load_scene(SCENES / "homogeneous-box.toml")
    nothing = bake_scene(box, tmp_path / "a")
    assert nothing.assets == [] and nothing.manifest["assets"] == []
    eight = bake_scene(box, tmp_path / "b", noise=True)
    (noise,) = eight.assets
    assert noise.kind == "noise" and noise.entry["dims"] == [64, 64, 64]
    assert noise.entry["from"]["cells"] == 8
    data = np.fromfile(tmp_path / "b" / noise.file, dtype="<f4").reshape(64, 64, 64)
    np.testing.assert_array_equal(data, noise_texture())
    four = bake_scene(box, tmp_path / "b", noise=True, noise_cells=4)
    assert four.assets[0].file != noise.file, "another period, another name"
    with pytest.raises(BakeError):
        bake_scene(box, tmp_path / "c", noise=True, noise_cells=6)
    assert not (tmp_path / "c").exists()


def test_digest_is_canonical() -> None:
    a = asset_digest("ramp", {"stops": [[0, 1, 1, 1, 1]], "size": 256})
    assert a == asset_digest("ramp", {"size": 256, "stops": [[0, 1, 1, 1, 1]]})
    assert a != asset_digest("ramp", {"stops": [[0, 1, 1, 1, 1]], "size": 128})
    assert a != asset_digest("noise", {"stops": [[0, 1, 1, 1, 1]], "size": 256})
    assert re.fullmatch(r"[0-9a-f]{64}", a)
    assert asset_file_name("ramp", a) == f"ramp-{a[:16]}.raw"


def test_a_128_cube_bakes_in_a_few_seconds(runner: Path, tmp_path: Path) -> None:
    values = np.random.default_rng(2).random((128, 128, 128), dtype=np.float32)
    scene = texture_scene(tmp_path, values)
    start = time.perf_counter()
    result = bake_scene(scene, tmp_path / "out", runner=runner, noise=True)
    elapsed = time.perf_counter() - start
    assert [a.kind for a in result.assets] == ["volume", "gradient", "maxgrid", "noise"]
    assert (tmp_path / "out" / result.assets[1].file).stat().st_size == 128**3 * 12
    assert elapsed < 10.0, f"{elapsed:.2f} s"  # about 1.5 s on 2 cores


# ---------------------------------------------------------------------------------------------
# The command


def test_cli_bake_of_the_smoke_scene(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "assets"
    done = run_cli("bake", SMOKE, "--out", out, "--noise", runner=runner)
    assert done.returncode == 0, done.describe()
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["scene"] == str(SMOKE.resolve())
    kinds = [entry["kind"] for entry in manifest["assets"]]
    assert kinds == ["volume", "gradient", "maxgrid", "noise"]
    names = [entry["file"] for entry in manifest["assets"]]
    assert sorted(p.name for p in out.iterdir()) == sorted([*names, MANIFEST_NAME])
    for entry in manifest["assets"]:
        assert f"baked  {entry['kind']:<8} {out / entry['file']}" in done.stdout, done.stdout
    volume, gradient, grid, noise = manifest["assets"]
    assert volume["dims"] == gradient["dims"] == [64, 64, 64]
    assert (volume["channels"], gradient["channels"], grid["channels"]) == (1, 3, 1)
    assert grid["dims"] == [8, 8, 8]
    sizes = {e["kind"]: (out / e["file"]).stat().st_size for e in manifest["assets"]}
    assert sizes == {"volume": 64**3 * 4, "gradient": 64**3 * 12, "maxgrid": 8**3 * 4,
                     "noise": 64**3 * 4}  # fmt: skip
    # The max grid bounds the voxels of its blocks: 8^3 blocks of a 64^3 volume.
    voxels = np.fromfile(out / volume["file"], dtype="<f4").reshape(64, 64, 64)
    maxima = np.fromfile(out / grid["file"], dtype="<f4").reshape(8, 8, 8)
    assert np.all(voxels.reshape(8, 8, 8, 8, 8, 8).max(axis=(1, 3, 5)) <= maxima)

    before = snapshot(out)
    time.sleep(0.01)
    again = run_cli("bake", SMOKE, "--out", out, "--noise", runner=runner)
    assert again.returncode == 0, again.describe()
    assert again.stdout.count("cached ") == 4 and "baked" not in again.stdout, again.stdout
    assert "bake.json" in again.stdout and "(unchanged)" in again.stdout
    assert snapshot(out) == before, "the second bake rewrites nothing"


def test_cli_bake_errors(runner: Path, tmp_path: Path) -> None:
    bad_cells = run_cli("bake", SMOKE, "--out", tmp_path / "a", "--noise", "--noise-cells", "3")
    assert bad_cells.returncode == 2, bad_cells.describe()
    assert "divisor of 256" in bad_cells.stderr
    lonely = run_cli("bake", SMOKE, "--out", tmp_path / "a", "--noise-cells", "4")
    assert lonely.returncode == 2 and "--noise-cells is only for --noise" in lonely.stderr
    assert not (tmp_path / "a").exists()
    bad_scene = run_cli("bake", SMOKE, "--out", tmp_path / "b", "--set", "volume.density=-1")
    assert bad_scene.returncode == 2
    assert "volume.density = -1: must be >= 0 (from --set)" in bad_scene.stderr
    short = tmp_path / "short.raw"
    short.write_bytes(b"\0" * 10)
    done = run_cli(
        "bake", SMOKE, "--out", tmp_path / "c", "--set", f"volume.file={json.dumps(str(short))}",
        runner=runner,
    )  # fmt: skip
    assert done.returncode == 2, done.describe()
    assert f'volume.file = "{short}": ' in done.stderr and "is 10 bytes" in done.stderr
    assert [p.name for p in (tmp_path / "c").iterdir()] == [], "no partial asset is left"
    no_runner = run_cli("bake", SMOKE, "--out", tmp_path / "d", runner=tmp_path / "none")
    assert no_runner.returncode == 1, no_runner.describe()
    assert "volume.file: reading it needs the runner: the runner" in no_runner.stderr


def test_the_max_grid_block_is_the_shaders_block() -> None:
    # The runner and march.glsl map skip-grid cells by VKVOL_SKIP_GRID_BLOCK voxels.
    header = (REPO_ROOT / "shaders" / "include" / "vkvol_interface.h").read_text()
    match = re.search(r"#define VKVOL_SKIP_GRID_BLOCK (\d+)", header)
    assert match is not None and int(match.group(1)) == MAX_GRID_BLOCK
