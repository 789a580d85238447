"""The flame and the explosion in the scene schema: their keys, defaults and bounds, the
conflicts between them (a profile or a ramp), and keys of other kinds or old names refused."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.images import write_exr
from support.scenes import (
    ORIGIN,
    assert_refused,
    explosion_raw,
    flame_raw,
    only_problem,
    problems,
)
from vkvol.scene import (
    DEFAULT_EXPLOSION_GRADIENT,
    DEFAULT_FLAME_GRADIENT,
    Explosion,
    Flame,
    load_scene,
    parse_scene,
)


def write_profile(path: Path, rgba: np.ndarray) -> Path:
    return write_exr(path, rgba)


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
    assert_refused(flame_raw(**{key: value}), f"volume.{key}", message)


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
    assert_refused(explosion_raw(**{key: value}), f"volume.{key}", message)


@pytest.mark.parametrize("key", ["distance_scale", "profile", "noise_cells"])
def test_keys_of_other_kinds_are_unknown_to_the_explosion(key: str) -> None:
    assert only_problem(explosion_raw(**{key: 1})) == f"{ORIGIN}: volume.{key}: unknown key"


def test_the_flames_old_noise_strength_is_refused_with_its_new_name() -> None:
    """`noise_strength` was renamed `noise_amp`, the name every kind uses: the old key is an
    error that says what to write instead, not an unknown key or a silent default."""
    line = only_problem(flame_raw(noise_strength=0.3))
    assert line == (
        f"{ORIGIN}: volume.noise_strength = 0.3: renamed: write volume.noise_amp (the noise "
        "amplitude, as for every kind)"
    )
    # With the new key beside it, still refused: one spelling only.
    assert problems(flame_raw(noise_strength=0.3, noise_amp=0.3))[0].startswith(
        f"{ORIGIN}: volume.noise_strength = 0.3: renamed: write volume.noise_amp"
    )
    volume = parse_scene(flame_raw(noise_amp=0.3)).volume
    assert isinstance(volume, Flame) and volume.noise_amp == 0.3
