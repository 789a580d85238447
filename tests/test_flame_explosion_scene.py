"""Pure-Python tests of the flame and explosion volumes: their keys, defaults and conflicts, the
jobs they make, and the flame's baked assets (the teardrop profile and the tileable noise)."""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np
import OpenEXR
import pytest
from support import REPO_ROOT, SCENES, STAGED_FILE, VOLUME_DEFAULTS, job_dict
from test_scene import ORIGIN, box_raw, only_problem
from vkvol.bake import (
    NOISE_SIZE,
    PROFILE_HEIGHT,
    PROFILE_WIDTH,
    BakeError,
    bake_scene,
    flame_assets,
    flame_profile,
    noise_texture,
)
from vkvol.job.build import build_job, shader_defines
from vkvol.job.stage import Stager
from vkvol.lut import bake_gradient
from vkvol.scene import (
    DEFAULT_EXPLOSION_GRADIENT,
    DEFAULT_FLAME_GRADIENT,
    Explosion,
    Flame,
    load_scene,
    parse_scene,
)

BOUNDS = [[-0.5, -1.0, -0.5], [0.5, 1.0, 0.5]]


def flame_raw(**volume: Any) -> dict[str, Any]:
    raw = box_raw()
    raw["render"] = {}
    raw["volume"] = {"kind": "flame", "bounds": BOUNDS, "density": 10, **volume}
    return raw


def explosion_raw(**volume: Any) -> dict[str, Any]:
    raw = box_raw()
    raw["render"] = {}
    raw["volume"] = {"kind": "explosion", "bounds": [[-1, -1, -1], [1, 1, 1]], "density": 5}
    raw["volume"].update(volume)
    return raw


def read_rgba(path: Path) -> np.ndarray:
    with OpenEXR.File(str(path)) as exr:
        return np.asarray(exr.channels()["RGBA"].pixels)


def write_profile(path: Path, rgba: np.ndarray) -> Path:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGBA": rgba.astype(np.float32)}) as exr:
        exr.write(str(path))
    return path


def test_the_new_kinds_have_their_defines() -> None:
    header = (REPO_ROOT / "shaders" / "include" / "vkvol_interface.h").read_text()
    for kind, raw in (("flame", flame_raw()), ("explosion", explosion_raw())):
        define = f"VKVOL_VOLUME_{kind.upper()}"
        (value,) = re.findall(rf"#define {define} (\d+)", header)
        assert shader_defines(parse_scene(raw)) == {"VKVOL_VOLUME_KIND": value}


# ---------------------------------------------------------------------------------------------
# The flame's keys


def test_flame_defaults() -> None:
    volume = parse_scene(flame_raw()).volume
    assert isinstance(volume, Flame)
    assert (volume.noise_freq, volume.noise_amp, volume.octaves) == (1.5, 0.2, 4)
    assert (volume.time, volume.time_scale) == (0.0, [0.0, -1.0, 0.0])
    assert volume.profile is None and volume.gradient is None
    assert volume.noise_cells == 8
    assert volume.ramp == DEFAULT_FLAME_GRADIENT


def test_flame_accepted(tmp_path: Path) -> None:
    write_profile(tmp_path / "p.exr", np.ones((4, 2, 4)))
    raw = flame_raw(
        noise_freq=3, noise_amp=0.5, octaves=8, time=-2.5, time_scale=[0, -2, 0.5],
        profile="p.exr", noise_cells=64,
    )  # fmt: skip
    volume = parse_scene(raw, ORIGIN, base_dir=tmp_path).volume
    assert isinstance(volume, Flame)
    assert volume.profile == (tmp_path / "p.exr").resolve()
    assert (volume.noise_freq, volume.noise_amp, volume.octaves) == (3.0, 0.5, 8)
    assert (volume.time, volume.time_scale, volume.noise_cells) == (-2.5, [0, -2, 0.5], 64)
    stops = [[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]
    volume = parse_scene(flame_raw(gradient=stops)).volume
    assert isinstance(volume, Flame) and volume.ramp == stops


@pytest.mark.parametrize("cells", [1, 2, 4, 8, 16, 32, 64])
def test_flame_noise_cells_are_powers_of_two(cells: int) -> None:
    volume = parse_scene(flame_raw(noise_cells=cells)).volume
    assert isinstance(volume, Flame) and volume.noise_cells == cells


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("noise_cells", 3, "must be a power of two (1, 2, 4 ... 64): the noise texture's period"),
        ("noise_cells", 48, "must be a power of two (1, 2, 4 ... 64): the noise texture's period"),
        ("noise_cells", 0, "must be >= 1"),
        ("noise_cells", 128, "must be <= 64"),
        ("noise_cells", 8.0, "must be an integer"),
        ("noise_cells", True, "must be an integer"),
        ("octaves", 0, "must be >= 1"),
        ("octaves", 9, "must be <= 8"),
        ("density", -1, "must be >= 0"),
        ("noise_amp", "0.2", "must be a number"),
        ("time_scale", [0, 1], "must be a list of 3 finite numbers"),
        ("gradient", [[0, 1, 1, 1, 1]], "needs at least 2 items, has 1"),
        ("profile", 7, "must be a string"),
    ],
)
def test_bad_flame_values(key: str, value: Any, message: str) -> None:
    line = only_problem(flame_raw(**{key: value}))
    assert line.startswith(f"{ORIGIN}: volume.{key} = "), line
    assert line.endswith(f": {message}"), line


@pytest.mark.parametrize("key", ["distance_scale", "thickness", "ramp"])
def test_keys_of_other_kinds_are_unknown_to_the_flame(key: str) -> None:
    assert only_problem(flame_raw(**{key: 1})) == f"{ORIGIN}: volume.{key}: unknown key"


def test_a_missing_profile_is_named(tmp_path: Path) -> None:
    line = only_problem(flame_raw(profile=str(tmp_path / "no.exr")))
    assert line == f'{ORIGIN}: volume.profile = "{tmp_path / "no.exr"}": file not found: ' + str(
        (tmp_path / "no.exr").resolve()
    )


def test_the_gradient_is_only_for_the_default_profile(tmp_path: Path) -> None:
    write_profile(tmp_path / "p.exr", np.ones((4, 2, 4)))
    raw = flame_raw(profile=str(tmp_path / "p.exr"), gradient=[[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]])
    assert only_problem(raw) == (
        f"{ORIGIN}: volume.gradient = [[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]: not with "
        "volume.profile, which gives the colour and opacity"
    )


def test_the_profile_is_relative_to_the_scene_file(tmp_path: Path) -> None:
    (tmp_path / "art").mkdir()
    write_profile(tmp_path / "art" / "candle.exr", np.ones((4, 2, 4)))
    scene_file = tmp_path / "f.toml"
    scene_file.write_text(
        "[camera]\neye = [0, 0, 4]\ntarget = [0, 0, 0]\nfov_y_deg = 40\n"
        "[image]\nwidth = 8\nheight = 8\n"
        '[volume]\nkind = "flame"\nbounds = [[-1, -1, -1], [1, 1, 1]]\ndensity = 1\n'
        'profile = "art/candle.exr"\n'
    )
    volume = load_scene(scene_file).volume
    assert isinstance(volume, Flame)
    assert volume.profile == (tmp_path / "art" / "candle.exr").resolve()


# ---------------------------------------------------------------------------------------------
# The explosion's keys


def test_explosion_defaults() -> None:
    volume = parse_scene(explosion_raw()).volume
    assert isinstance(volume, Explosion)
    assert (volume.noise_freq, volume.noise_amp, volume.octaves) == (2.0, 0.35, 4)
    assert (volume.time, volume.time_scale) == (1.0, [0.0, 0.5, 0.0])
    assert (volume.start_radius, volume.final_radius, volume.expansion_time) == (0.15, 0.75, 0.5)
    assert (volume.thickness, volume.cooling_time, volume.fade_time) == (0.4, 1.2, 6.0)
    assert volume.gradient == DEFAULT_EXPLOSION_GRADIENT


def test_the_default_explosion_ramp_is_fire_then_opaque_smoke() -> None:
    stops = np.array(DEFAULT_EXPLOSION_GRADIENT)
    assert stops[:, 0].tolist() == [0.0, 0.25, 0.5, 0.7, 1.0]
    core, orange, red, dark, grey = stops[:, 1:]
    assert 6.0 <= core[:3].max() <= 8.0 and core[:3].min() > 1.0, "a white-hot HDR core"
    assert orange[0] > orange[1] > orange[2] and orange[0] > 1.0
    assert red[0] > 5 * red[1] and red[0] > 5 * red[2], "deep red"
    for smoke in (dark, grey):
        assert np.ptp(smoke[:3]) < 0.05, "smoke is grey"
        assert 0.5 <= smoke[3] <= 0.8, "and opaque, unlike the fireball's"
    assert dark[:3].max() < grey[:3].max()


def test_explosion_accepted() -> None:
    raw = explosion_raw(
        time=0, start_radius=0.5, final_radius=0.2, expansion_time=2, thickness=0.1,
        cooling_time=0.3, fade_time=100, noise_amp=0, octaves=1,
    )  # fmt: skip
    volume = parse_scene(raw).volume
    assert isinstance(volume, Explosion)
    named = ("start_radius", "final_radius", "expansion_time", "thickness", "cooling_time")
    assert [getattr(volume, key) for key in named] == [0.5, 0.2, 2.0, 0.1, 0.3]
    assert (volume.fade_time, volume.time) == (100.0, 0.0)


@pytest.mark.parametrize(
    "key",
    ["start_radius", "final_radius", "expansion_time", "thickness", "cooling_time", "fade_time"],
)
@pytest.mark.parametrize("value", [0, -0.5])
def test_explosion_times_and_sizes_are_positive(key: str, value: float) -> None:
    assert only_problem(explosion_raw(**{key: value})) == (
        f"{ORIGIN}: volume.{key} = {value}: must be > 0"
    )


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("time", -0.1, "must be >= 0"),
        ("time", float("nan"), "must be a finite number"),
        ("thickness", "0.4", "must be a number"),
        ("octaves", 0, "must be >= 1"),
        ("density", -1, "must be >= 0"),
        ("gradient", [[0, 1, 1, 1, 2], [1, 0, 0, 0, 0]], "stop 0: alpha 2.0 is outside [0, 1]"),
    ],
)
def test_bad_explosion_values(key: str, value: Any, message: str) -> None:
    line = only_problem(explosion_raw(**{key: value}))
    assert line.startswith(f"{ORIGIN}: volume.{key} = "), line
    assert line.endswith(f": {message}"), line


@pytest.mark.parametrize("key", ["distance_scale", "profile", "noise_cells"])
def test_keys_of_other_kinds_are_unknown_to_the_explosion(key: str) -> None:
    assert only_problem(explosion_raw(**{key: 1})) == f"{ORIGIN}: volume.{key}: unknown key"


# ---------------------------------------------------------------------------------------------
# Jobs


def test_explosion_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "explosion.toml")
    volume = scene.volume
    assert isinstance(volume, Explosion)
    job = job_dict(scene, "explosion", tmp_path, root=REPO_ROOT)
    assert set(job) == {"version", "luts", "textures", "pictures", "images"}
    assert list(job["luts"]) == ["gradient"] and (job["textures"], job["pictures"]) == ({}, {})
    np.testing.assert_array_equal(np.array(job["luts"]["gradient"]), bake_gradient(volume.gradient))
    (image,) = job["images"]
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": "6"}
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": volume.bounds[0],
        "bounds_max": volume.bounds[1],
        "density": volume.density,
        "lut": "gradient",
        "noise_freq": volume.noise_freq,
        "noise_amp": volume.noise_amp,
        "octaves": volume.octaves,
        "time": volume.time,
        "time_scale": volume.time_scale,
        "explosion": {
            "start_radius": volume.start_radius, "final_radius": volume.final_radius,
            "expansion_time": volume.expansion_time, "thickness": volume.thickness,
            "cooling_time": volume.cooling_time, "fade_time": volume.fade_time,
        },
    }  # fmt: skip


def test_flame_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "flame.toml")
    volume = scene.volume
    assert isinstance(volume, Flame) and volume.profile is None
    assets = tmp_path / "assets"
    job = job_dict(scene, "flame", tmp_path, root=REPO_ROOT, assets_dir=assets)
    assert set(job) == {"version", "luts", "pictures", "textures", "images"}
    assert job["luts"] == {}, "no ramp: the profile"
    profile = Path(job["pictures"]["profile"])
    assert set(job["pictures"]) == {"profile"}
    # Inside the job's folder: named relative to it.
    assert not profile.is_absolute() and profile.parent == Path("assets")
    assert profile.name.startswith("profile-") and profile.suffix == ".exr"
    (noise,) = job["textures"].values()
    assert set(job["textures"]) == {"noise"}
    assert noise["dims"] == [64, 64, 64] and noise["type"] == "f32"
    assert Path(noise["path"]).parent == Path("assets")
    assert (tmp_path / noise["path"]).stat().st_size == 64**3 * 4
    (image,) = job["images"]
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": "5"}
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": volume.bounds[0],
        "bounds_max": volume.bounds[1],
        "density": volume.density,
        "profile": "profile",
        "noise_texture": "noise",
        "noise_freq": volume.noise_freq,
        "noise_amp": volume.noise_amp,
        "octaves": volume.octaves,
        "time": volume.time,
        "time_scale": volume.time_scale,
    }
    assert sorted(p.name for p in assets.iterdir()) == sorted(
        ["bake.json", profile.name, Path(noise["path"]).name]
    )


def test_a_flame_with_its_own_profile_bakes_only_the_noise(tmp_path: Path) -> None:
    mine = write_profile(tmp_path / "mine.exr", np.ones((8, 4, 4)))
    scene = parse_scene(flame_raw(profile=str(mine), noise_cells=2), ORIGIN)
    job_dir = tmp_path / "job"
    job = job_dict(scene, "x", job_dir, root=REPO_ROOT, assets_dir=job_dir / "assets")
    # The user's own profile, outside the job's folder: staged into it.
    assert set(job["pictures"]) == {"profile"}
    assert STAGED_FILE.fullmatch(job["pictures"]["profile"]), job["pictures"]
    assert job["pictures"]["profile"].endswith("/mine.exr")
    assert (job_dir / job["pictures"]["profile"]).read_bytes() == mine.read_bytes()
    (asset,) = [p for p in (job_dir / "assets").iterdir() if p.suffix == ".raw"]
    assert job["textures"]["noise"]["path"] == f"assets/{asset.name}"
    data = np.fromfile(asset, dtype="<f4").reshape(64, 64, 64)
    np.testing.assert_array_equal(data, noise_texture(NOISE_SIZE, 2))
    assert not list((job_dir / "assets").glob("profile-*"))


def test_a_flame_job_needs_an_assets_folder(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="assets_dir"):
        build_job(parse_scene(flame_raw()), "x", Stager(tmp_path), root=REPO_ROOT)


def test_flame_assets_are_only_for_flames(tmp_path: Path) -> None:
    with pytest.raises(BakeError, match="only a flame"):
        flame_assets(parse_scene(explosion_raw()), tmp_path)


# ---------------------------------------------------------------------------------------------
# The baked profile


def profile_geometry(rgba: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row (top first): the flame's width in texels and its largest alpha."""
    inside = rgba[..., 3] > 0
    return inside.sum(axis=1), rgba[..., 3].max(axis=1)


def test_the_profile_shape_and_type() -> None:
    rgba = flame_profile(DEFAULT_FLAME_GRADIENT)
    assert rgba.shape == (PROFILE_HEIGHT, PROFILE_WIDTH, 4) == (128, 64, 4)
    assert rgba.dtype == np.float32 and rgba.flags.c_contiguous
    assert np.all(np.isfinite(rgba)) and rgba.min() >= 0.0
    assert rgba[..., 3].max() <= 1.0
    assert flame_profile(DEFAULT_FLAME_GRADIENT, 16, 40).shape == (40, 16, 4)


def test_the_profile_is_a_teardrop_clear_of_every_edge() -> None:
    rgba = flame_profile(DEFAULT_FLAME_GRADIENT)
    height = rgba.shape[0]
    widths, _ = profile_geometry(rgba)
    rows = np.flatnonzero(widths)
    top, bottom = rows[0], rows[-1]
    # The look-up clamps at the edges: they must be clear (nothing beyond the box's side, above
    # the tip or below the base), and so is every texel outside the shape.
    assert np.all(rgba[:, -8:] == 0.0), "the right edge (the box's side) is clear"
    assert np.all(rgba[:4] == 0.0) and np.all(rgba[-4:] == 0.0)
    assert np.all(rgba[rgba[..., 3] == 0.0] == 0.0), "nothing but the flame has colour"
    # The tip near the top, the base above the bottom; widest in the bottom third.
    assert top < 0.12 * height, top
    assert bottom > 0.8 * height, bottom
    widest = int(np.argmax(widths))
    assert widest > height * 2 / 3, widest
    # It narrows monotonically from its widest row to the tip, to a point.
    assert np.all(np.diff(widths[top : widest + 1]) >= 0)
    assert widths[top] <= 2 and widths[widest] >= 0.4 * rgba.shape[1]
    # The flame is solid between its outline and the axis.
    for row in rows:
        assert np.all(rgba[row, : widths[row], 3] > 0), row


def test_the_profile_is_hot_in_the_round_part_and_cool_at_the_tip() -> None:
    rgba = flame_profile(DEFAULT_FLAME_GRADIENT)
    height = rgba.shape[0]
    luminance = rgba[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    hottest = np.unravel_index(np.argmax(luminance), luminance.shape)
    assert hottest[1] < 4, "on the axis"
    assert 0.55 * height < hottest[0] < 0.8 * height, "in the lower part"
    assert luminance.max() > 4.0, "HDR: the core is brighter than 1"
    widths, _ = profile_geometry(rgba)
    top = np.flatnonzero(widths)[0]
    assert luminance[top : top + 4].max() < 0.25 * luminance.max()
    # Along the axis, the colour warms from red at the tip to white in the core.
    axis = rgba[:, 0, :3]
    tip = axis[top + 2]
    assert tip[0] > 2 * tip[2], "a red-orange tip"
    core = axis[hottest[0]]
    assert core[2] > 0.4 * core[0], "a white-yellow core"


def test_the_profile_follows_the_gradient_and_the_box() -> None:
    default = flame_profile(DEFAULT_FLAME_GRADIENT)
    blue = [[0.0, 0.0, 0.0, 5.0, 1.0], [1.0, 0.0, 0.0, 1.0, 0.0]]
    mine = flame_profile(blue)
    assert np.array_equal(mine[..., 3] > 0, default[..., 3] > 0), "the same shape"
    assert np.all(mine[..., :2] == 0) and mine[..., 2].max() > 3.0
    # Round in world space: a wider box gets a profile that is narrower in texels.
    wide = flame_profile(DEFAULT_FLAME_GRADIENT, aspect=1.0)
    assert (wide[..., 3] > 0).sum(axis=1).max() <= (default[..., 3] > 0).sum(axis=1).max()
    with pytest.raises(BakeError):
        flame_profile(DEFAULT_FLAME_GRADIENT, 1, 128)
    with pytest.raises(BakeError):
        flame_profile(DEFAULT_FLAME_GRADIENT, aspect=0.0)


def test_the_flame_bake_is_content_addressed(tmp_path: Path) -> None:
    scene = parse_scene(flame_raw())
    first = bake_scene(scene, tmp_path / "a")
    assert [a.kind for a in first.assets] == ["profile", "noise"]
    assert [a.cached for a in first.assets] == [False, False]
    profile, noise = first.assets
    assert profile.file.startswith("profile-") and profile.file.endswith(".exr")
    assert len(profile.file) == len("profile-") + 16 + len(".exr")
    assert noise.entry["from"]["cells"] == 8
    stored = read_rgba(tmp_path / "a" / profile.file)
    np.testing.assert_array_equal(stored, flame_profile(DEFAULT_FLAME_GRADIENT, aspect=2.0))
    times = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "a").iterdir()}

    again = bake_scene(scene, tmp_path / "a")
    assert [a.cached for a in again.assets] == [True, True]
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "a").iterdir()} == times
    elsewhere = bake_scene(scene, tmp_path / "b")
    assert [a.file for a in elsewhere.assets] == [a.file for a in first.assets], "same names"

    def names(**changes: Any) -> list[str]:
        raw = flame_raw(**changes)
        return [a.file for a in bake_scene(parse_scene(raw), tmp_path / "c").assets]

    base = [a.file for a in first.assets]
    stops = copy.deepcopy(DEFAULT_FLAME_GRADIENT)
    stops[0][1] = 5.0
    changed = names(gradient=stops)
    assert changed[0] != base[0] and changed[1] == base[1], "another ramp, another profile"
    changed = names(bounds=[[-1, -1, -1], [1, 1, 1]])
    assert changed[0] != base[0] and changed[1] == base[1], "another aspect, another profile"
    changed = names(noise_cells=4)
    assert changed[0] == base[0] and changed[1] != base[1], "another period, another noise"
    # Neither the density nor the time change an asset.
    assert names(density=3, time=5, noise_amp=0.4) == base


def test_bake_with_noise_lists_the_flames_noise_once(tmp_path: Path) -> None:
    result = bake_scene(parse_scene(flame_raw()), tmp_path, noise=True)
    assert [a.kind for a in result.assets] == ["profile", "noise"]
    result = bake_scene(parse_scene(flame_raw()), tmp_path, noise=True, noise_cells=4)
    assert [a.kind for a in result.assets] == ["profile", "noise", "noise"]


def test_the_explosion_bakes_its_ramp(tmp_path: Path) -> None:
    scene = parse_scene(explosion_raw())
    (asset,) = bake_scene(scene, tmp_path).assets
    assert asset.kind == "ramp"
    data = np.fromfile(tmp_path / asset.file, dtype="<f4").reshape(256, 4)
    assert isinstance(scene.volume, Explosion)
    np.testing.assert_array_equal(data, bake_gradient(scene.volume.gradient).astype(np.float32))
