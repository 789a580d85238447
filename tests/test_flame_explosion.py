"""The flame and the explosion end to end: `vkvol render` with the validation layers on, the
flame's baked assets reused by a second render, and the profile image read the way the contract
says (x from the axis, the top row the top of the flame)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
from conftest import RenderScene
from support import SCENES, assert_validation_clean, load_manifest, read_exr, run_cli
from test_flame_explosion_scene import write_profile

FLAME = SCENES / "flame.toml"
EXPLOSION = SCENES / "explosion.toml"


def extent(mask: npt.NDArray[np.bool_]) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) rows and columns of the True pixels."""
    rows, columns = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return int(rows[0]), int(rows[-1]), int(columns[0]), int(columns[-1])


def test_the_flame_renders_as_a_flame(render_scene: RenderScene) -> None:
    rendered = render_scene(FLAME)
    pixels = rendered.pixels()
    assert pixels.shape == (384, 256, 4)
    assert np.all(np.isfinite(pixels))
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    assert alpha.min() >= 0.0 and alpha.max() <= 1.0
    assert alpha.max() > 0.5 and rgb.max() > 2.0, "an opaque, HDR-bright core"
    top, bottom, left, right = extent(alpha > 0.05)
    height, width = bottom - top, right - left
    assert height > 2.0 * width, (height, width)  # tall and thin
    assert abs((left + right) / 2 - 128) < 12, "on the axis"
    assert alpha[:, :40].max() < 0.01 and alpha[:, -40:].max() < 0.01, "clear at the sides"
    # Brightest low down, fading to a tip at the top: the bright part is below the middle of
    # its extent, and the top quarter is dimmer than the bottom half.
    luminance = rgb @ np.array([0.2126, 0.7152, 0.0722])
    row = int(np.argmax(luminance.max(axis=1)))
    assert row > (top + bottom) / 2, (row, top, bottom)
    quarter = top + (bottom - top) // 4
    assert luminance[top:quarter].max() < 0.5 * luminance[(top + bottom) // 2 :].max()
    # Warm: red over green over blue where it glows.
    glow = alpha > 0.2
    mean = rgb[glow].mean(axis=0)
    assert mean[0] > mean[1] > mean[2], mean


def test_the_flames_assets_are_reused(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = run_cli("render", FLAME, "--out", out, "--validation", runner=runner)
    assert first.returncode == 0, first.describe()
    assets = out / "assets"
    before = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in assets.iterdir()}
    assert sorted(name.split("-")[0] for name in before) == ["bake.json", "noise", "profile"]
    image = read_exr(out / "flame.exr")

    second = run_cli("render", FLAME, "--out", out, "--validation", runner=runner)
    assert second.returncode == 0, second.describe()
    assert_validation_clean(load_manifest(out))
    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in assets.iterdir()}
    assert after == before, "nothing baked again, nothing rewritten"
    assert np.array_equal(read_exr(out / "flame.exr"), image)
    # Another period is another noise texture beside the first.
    third = run_cli("render", FLAME, "--out", out, "--set", "volume.noise_cells=2", runner=runner)
    assert third.returncode == 0, third.describe()
    noises = sorted(p.name for p in assets.glob("noise-*.raw"))
    assert len(noises) == 2 and set(before) < {p.name for p in assets.iterdir()}


def test_the_flame_scrolls_with_time(render_scene: RenderScene) -> None:
    small = ("image.width=64", "image.height=96", "render.steps=64")
    still = render_scene(FLAME, *small).pixels()
    later = render_scene(FLAME, *small, "volume.time=0.3").pixels()
    assert not np.array_equal(still, later)
    assert np.abs(still[..., 3] - later[..., 3]).max() > 0.05


def test_the_profile_is_read_as_the_contract_says(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    # A profile opaque only near the axis (x < 1/2) and only in the top half of the image, seen
    # without turbulence straight from the front: a cylinder of half the box's radius, in the
    # upper half of the box only.
    profile = np.zeros((64, 32, 4), dtype=np.float32)
    profile[:32, :16] = [2.0, 1.0, 0.5, 1.0]
    path = write_profile(tmp_path / "upper.exr", profile)
    pixels = render_scene(
        FLAME, f'volume.profile="{path}"', "volume.noise_amp=0.0", "camera.eye=[0, 0, 6]",
        "camera.fov_y_deg=30", "image.width=96", "image.height=96", "render.steps=128",
    ).pixels()  # fmt: skip
    alpha = pixels[..., 3]
    assert alpha[:48].max() > 0.9, "the upper half shows"
    assert alpha[52:].max() < 1e-3, "the lower half is empty"
    top, bottom, left, right = extent(alpha > 0.5)
    assert bottom <= 48 and top > 2
    # The box is 1 wide, the cylinder 0.5; the whole box spans 2 / (2 * 6 * tan 15) = 62 % of
    # the image height at the front face (a little less towards the back): the cylinder is
    # about a sixth of the image wide.
    assert 0.12 * 96 < right - left < 0.22 * 96, (left, right)


def test_the_explosion_shows_fire_and_smoke(render_scene: RenderScene) -> None:
    rendered = render_scene(EXPLOSION)
    pixels = rendered.pixels()
    assert pixels.shape == (320, 320, 4)
    assert np.all(np.isfinite(pixels))
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    assert alpha.max() > 0.9 and alpha[:10].max() < 0.01, "opaque, inside the frame"
    # Premultiplied: the colour per unit opacity tells fire from smoke.
    seen = alpha > 0.3
    colour = rgb[seen] / alpha[seen, None]
    fire = (colour[:, 0] > 1.0) & (colour[:, 0] > 3 * colour[:, 2])
    smoke = (colour.max(axis=1) < 0.4) & (np.ptp(colour, axis=1) < 0.1)
    assert fire.mean() > 0.1, fire.mean()
    assert smoke.mean() > 0.1, smoke.mean()
    # The fire is inside: the centre is hotter than the rim.
    centre = rgb[150:170, 150:170, 0].mean()
    assert centre > 4 * rgb[seen, 0].min() and centre > 1.0


def test_the_explosion_grows_and_cools(render_scene: RenderScene) -> None:
    small = ("image.width=64", "image.height=64", "render.steps=64")
    early = render_scene(EXPLOSION, *small, "volume.time=0.1").pixels()
    late = render_scene(EXPLOSION, *small, "volume.time=2.0").pixels()
    assert (late[..., 3] > 0.2).sum() > 1.5 * (early[..., 3] > 0.2).sum(), "it expands"
    hot_early = (early[..., 0] / np.maximum(early[..., 3], 1e-6))[early[..., 3] > 0.3].max()
    hot_late = (late[..., 0] / np.maximum(late[..., 3], 1e-6))[late[..., 3] > 0.3].max()
    assert hot_early > 3 * hot_late, (hot_early, hot_late)


def test_cli_bake_of_the_flame(tmp_path: Path) -> None:
    done = run_cli("bake", FLAME, "--out", tmp_path)
    assert done.returncode == 0, done.describe()
    lines = done.stdout.splitlines()
    assert lines[0].startswith("vkvol: baked  profile  ") and lines[0].endswith(".exr")
    assert lines[1].startswith("vkvol: baked  noise    ") and lines[1].endswith(".raw")
    again = run_cli("bake", FLAME, "--out", tmp_path)
    assert [line.split()[1] for line in again.stdout.splitlines()[:2]] == ["cached", "cached"]
    assert "(unchanged)" in again.stdout


def test_cli_render_names_an_assets_folder_it_cannot_write(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "assets").write_text("a file, not a folder")
    done = run_cli("render", FLAME, "--out", out)
    assert done.returncode == 1, done.describe()
    assert done.stderr.startswith(f"vkvol: error: cannot bake the assets into {out / 'assets'}: ")
    assert not (out / "job.json").exists()
