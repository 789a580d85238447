"""Closed-form reference images (issue #4): for the homogeneous box and the analytic media, the
exact image in fp64 from the scene conventions alone (pixel centres, row 0 at the top, the
pinhole camera), for `vkvol reference SCENE --out DIR` and the accuracy tests; for the procedural
volumes and unlit texture volumes, the converged fp64 integration (`procedural_reference`)."""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenEXR

from .files import write_rgba
from .job import texture_bounds
from .lut import bake_gradient
from .runner import RunnerNotFoundError
from .scene import AnalyticVolume, HomogeneousBox, Scene, SceneError, TextureVolume
from .volume_files import VolumeFileError, volume_info

Array = npt.NDArray[np.float64]
_erf = np.frompyfunc(math.erf, 1, 1)


class NoClosedFormError(ValueError):
    """The scene has no closed form here."""


def camera_rays(scene: Scene) -> tuple[Array, Array]:
    """The eye and the unit ray direction of every pixel, (H, W, 3), in fp64."""
    camera, width, height = scene.camera, scene.image.width, scene.image.height
    eye = np.array(camera.eye, dtype=np.float64)
    forward = np.array(camera.target) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array(camera.up, dtype=np.float64))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_half = math.tan(math.radians(camera.fov_y_deg) / 2)
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    u = (i + 0.5) / width
    v = (j + 0.5) / height
    d = (
        forward
        + ((2 * u - 1) * tan_half * width / height)[..., None] * right
        + ((1 - 2 * v) * tan_half)[..., None] * up
    )
    return eye, d / np.linalg.norm(d, axis=-1, keepdims=True)


def box_interval(eye: Array, d: Array, lo: Array, hi: Array) -> tuple[Array, Array]:
    """[t_near, t_far] of each ray in the closed box, t_near >= 0; t_far < t_near: a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - eye) / d
        t1 = (hi - eye) / d
    t0 = np.where(d == 0, np.where((eye >= lo) & (eye <= hi), -np.inf, np.inf), t0)
    t1 = np.where(d == 0, np.where((eye >= lo) & (eye <= hi), np.inf, -np.inf), t1)
    t_near = np.maximum(np.minimum(t0, t1).max(-1), 0.0)
    t_far = np.maximum(t0, t1).min(-1)
    return t_near, t_far


def optical_depth(scene: Scene) -> Array:
    """tau per pixel in closed form, (H, W)."""
    volume = scene.volume
    if not isinstance(volume, HomogeneousBox | AnalyticVolume):
        raise NoClosedFormError(
            f"volume.kind = {volume.kind!r}: closed forms exist for homogeneous-box and analytic"
        )
    lo, hi = (np.array(corner, dtype=np.float64) for corner in volume.bounds)
    eye, d = camera_rays(scene)
    t0, t1 = box_interval(eye, d, lo, hi)
    hit = t1 > t0
    t1 = np.where(hit, t1, t0)
    sigma = volume.density
    if isinstance(volume, HomogeneousBox):
        return sigma * (t1 - t0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    start = (eye - centre) / half  # box coordinates u(t) = start + t * rate
    rate = d / half
    ux0, vx = start[0], rate[..., 0]
    shape = volume.shape
    if shape == "linear-ramp":
        return sigma / 2 * ((1 + ux0) * (t1 - t0) + vx * (t1**2 - t0**2) / 2)
    if shape == "quadratic-ramp":
        return sigma * (
            ux0**2 * (t1 - t0) + ux0 * vx * (t1**2 - t0**2) + vx**2 * (t1**3 - t0**3) / 3
        )
    if shape == "step-edge":
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = -ux0 / vx
        a = np.where(vx > 0, np.maximum(t0, crossing), t0)
        b = np.where(vx < 0, np.minimum(t1, crossing), t1)
        inside = np.where(vx == 0, ux0 > 0, b > a)
        return sigma * np.where(inside, np.where(vx == 0, t1 - t0, b - a), 0.0)
    a = np.sum(rate * rate, axis=-1)
    b = 2 * np.sum(start * rate, axis=-1)
    c = float(start @ start)
    if shape == "sphere":
        disc = b * b - 4 * a * (c - 1)
        root = np.sqrt(np.maximum(disc, 0.0))
        enter = np.maximum((-b - root) / (2 * a), t0)
        leave = np.minimum((-b + root) / (2 * a), t1)
        return sigma * np.where(disc > 0, np.maximum(leave - enter, 0.0), 0.0)
    if shape == "gaussian":
        # exp(-(a t^2 + b t + c) / (2 w^2)): complete the square and integrate with erf.
        w2 = 2 * volume.width**2
        m = -b / (2 * a)
        k = np.exp(-(c - b * b / (4 * a)) / w2)
        s = np.sqrt(a / w2)
        erf = _erf(s * (t1 - m)).astype(np.float64) - _erf(s * (t0 - m)).astype(np.float64)
        return sigma * k * math.sqrt(math.pi) / (2 * s) * erf
    raise NoClosedFormError(f"volume.shape = {shape!r}: no closed form")  # pragma: no cover


def reference_image(scene: Scene) -> npt.NDArray[np.float32]:
    """The exact RGBA image (H, W, 4) as the runner writes it (render.mode). The closed forms
    know neither light nor geometry: a scene with [lighting] or [geometry] is refused."""
    for table, value in (("[lighting]", scene.lighting), ("[geometry]", scene.geometry)):
        if value is not None:
            raise NoClosedFormError(
                f"the closed form has no {table}: it is the unlit medium alone; remove the table"
            )
    tau = optical_depth(scene)
    transmittance = np.exp(-tau)
    opacity = -np.expm1(-tau)
    image = np.zeros((*tau.shape, 4))
    if scene.render.mode == "absorption":
        image[..., :3] = transmittance[..., None] * np.array(scene.render.background[:3])
    else:  # constant emission colour: the integral of T sigma c dt is c (1 - T)
        image[..., :3] = opacity[..., None] * np.array(scene.volume.color)
    image[..., 3] = opacity
    return image.astype(np.float32)


def write_reference(scene: Scene, path: Path, tolerance: float = 1e-3) -> str:
    """Write the reference EXR: closed form where there is one, else the converged fp64
    integration (the procedural volumes and unlit texture volumes). Returns how it was made."""
    if scene.volume.kind in INTEGRATED_KINDS:
        converged = procedural_reference(scene, tolerance, assets_dir=path.parent / "assets")
        image = converged.image.astype(np.float32)
        how = (
            f"fp64 integration, {converged.steps} steps, last doubling changed "
            f"{converged.change:.2e} (tolerance {tolerance:g})"
        )
    else:
        image = reference_image(scene)
        how = "closed form"
    write_rgba(path, image)
    return how


# ---------------------------------------------------------------------------------------------
# The fp64 CPU integrator for the procedural fireball: the shader's volume function ported (the
# same Improved Noise with Perlin's table, the same time wrap, the LUT read as the GPU's linear
# filter reads it), integrated with the shader's per-segment formula, in fp64, with the step
# count doubled until the image stops changing by more than the tolerance.


def _turbulence(p: Array, frequency: float, offset: Array, octaves: int) -> Array:
    """The shader's procedural turbulence: sum of |noise| over octaves, offsets wrapped."""
    from .bake import improved_noise  # noqa: PLC0415 - bake imports this module's neighbours

    total = np.zeros(len(p))
    scale = 1.0
    for _ in range(octaves):
        q = p * frequency * scale + np.mod(offset * scale, 256.0)
        total += np.abs(improved_noise(q[:, 0], q[:, 1], q[:, 2])) / scale
        scale *= 2.0
    return total


def _lut(stops: Any, u: Array) -> Array:
    """A baked ramp read at u as the GPU's linear filter reads it (texel centres, clamped)."""
    return _read_lut(bake_gradient(stops), u)


def _read_lut(table: Array, u: Array) -> Array:
    """A baked (N, 4) table read at u as the GPU's linear filter reads it: texel centres at
    (i + 0.5) / N, clamped to the end texels outside them."""
    position = np.clip(u * len(table) - 0.5, 0.0, len(table) - 1.0)
    base = np.minimum(np.floor(position).astype(np.int64), len(table) - 2)
    fraction = (position - base)[:, None]
    return table[base] + fraction * (table[base + 1] - table[base])


def _linear_filter(texture: Array, coordinates: Array, repeat: bool) -> Array:
    """Trilinear (3D, (D, H, W)) or bilinear (2D, (H, W, C)) filtering at normalised
    coordinates (N, 3) or (N, 2), x first, texel centres at (i + 0.5) / n, as the GPU samples."""
    axes = coordinates.shape[1]
    if axes == 3 and texture.ndim == 3:
        return _trilinear(texture, coordinates, repeat)
    sizes = texture.shape[:axes][::-1]
    position = coordinates * np.array(sizes) - 0.5
    base = np.floor(position)
    fraction = position - base
    result = 0.0
    for corner in range(1 << axes):
        index, weight = [], np.ones(len(coordinates))
        for a in range(axes):
            bit = (corner >> a) & 1
            i = base[:, a].astype(np.int64) + bit
            i = np.mod(i, sizes[a]) if repeat else np.clip(i, 0, sizes[a] - 1)
            index.append(i)
            weight = weight * (fraction[:, a] if bit else 1 - fraction[:, a])
        value = texture[tuple(index[::-1])]  # arrays are stored slowest axis first
        result = result + (weight[:, None] * value if value.ndim == 2 else weight * value)
    return result


def _trilinear(texture: Array, coordinates: Array, repeat: bool) -> Array:
    """_linear_filter of a scalar 3D texture, by flat gathers and nested lerps (the integrator
    of a large texture volume spends its time here)."""
    depth, height, width = texture.shape
    flat = texture.reshape(-1)
    position = coordinates * np.array([width, height, depth], dtype=np.float64) - 0.5
    base = np.floor(position)
    fx, fy, fz = (position - base).T
    corners = []
    for a, size in enumerate((width, height, depth)):
        i = base[:, a].astype(np.int64)
        if repeat:
            corners.append((np.mod(i, size), np.mod(i + 1, size)))
        else:
            corners.append((np.clip(i, 0, size - 1), np.clip(i + 1, 0, size - 1)))
    (x0, x1), (y0, y1), (z0, z1) = corners
    rows = [(z * height + y) * width for z in (z0, z1) for y in (y0, y1)]
    lerps = []
    for row in rows:  # along x, for (z0, y0), (z0, y1), (z1, y0), (z1, y1)
        v0 = np.take(flat, row + x0)
        lerps.append(v0 + fx * (np.take(flat, row + x1) - v0))
    c0 = lerps[0] + fy * (lerps[1] - lerps[0])
    c1 = lerps[2] + fy * (lerps[3] - lerps[2])
    return c0 + fz * (c1 - c0)


@dataclass
class _Assets:
    noise: Array | None = None  # (D, H, W) for the flame
    profile: Array | None = None  # (H, W, 4)
    voxels: Array | None = None  # (D, H, W) for a texture volume, u8 and u16 scaled to [0, 1]
    ramp: Array | None = None  # its baked transfer function, (LUT_SIZE, 4)
    bounds: Array | None = None  # (2, 3): the texture's bounds (an OpenVDB file's own)


def _flame_assets(scene: Scene, assets_dir: Path | None) -> _Assets:
    from .bake import NOISE_SIZE, flame_assets  # noqa: PLC0415

    if assets_dir is None:
        raise NoClosedFormError("the flame's fp64 integration needs its baked assets folder")
    files = flame_assets(scene, assets_dir)
    noise = np.fromfile(files.noise, dtype=np.float32).astype(np.float64)
    with OpenEXR.File(str(files.profile)) as exr:
        channels = exr.channels()
        pixels = channels["RGBA"].pixels if "RGBA" in channels else channels["RGB"].pixels
    profile = np.asarray(pixels, dtype=np.float64)
    if profile.shape[2] == 3:
        profile = np.concatenate([profile, np.ones((*profile.shape[:2], 1))], axis=2)
    return _Assets(noise.reshape((NOISE_SIZE,) * 3), profile)


_RAW_TYPES = {"u8": ("<u1", 255.0), "u16": ("<u2", 65535.0), "f32": ("<f4", None)}


def read_voxels(volume: TextureVolume, runner: Path | None = None) -> Array:
    """A texture volume's voxels, (D, H, W) in fp64, as the runner uploads them: a .raw file
    read here (x fastest, little-endian, u8 and u16 scaled to [0, 1]); a TIFF or OpenVDB file
    converted to raw f32 by `vkvol-runner volume-info --f32`, so both sides see the same voxels.
    A file that cannot be read is a NoClosedFormError saying why."""
    if volume.file.suffix.lower() == ".raw":
        assert volume.dims is not None and volume.type is not None  # the schema asks for them
        dtype, scale = _RAW_TYPES[volume.type]
        width, height, depth = volume.dims
        expected = width * height * depth * np.dtype(dtype).itemsize
        size = volume.file.stat().st_size
        if size != expected:
            raise NoClosedFormError(
                f"volume.file {volume.file}: is {size} bytes, {width}x{height}x{depth} "
                f"{volume.type} voxels need {expected}"
            )
        values = np.fromfile(volume.file, dtype=dtype).astype(np.float64)
        return (values / scale if scale else values).reshape(depth, height, width)
    with tempfile.TemporaryDirectory(prefix="vkvol-voxels-") as temporary:
        converted = Path(temporary) / "voxels.f32"
        try:
            info = volume_info(volume.file, f32_out=converted, runner=runner)
        except (VolumeFileError, RunnerNotFoundError) as error:
            raise NoClosedFormError(
                f"volume.file {volume.file}: the fp64 integrator reads its voxels through the "
                f"runner: {error}"
            ) from None
        width, height, depth = (int(n) for n in info["dims"])
        values = np.fromfile(converted, dtype="<f4").astype(np.float64)
    if values.size != width * height * depth:
        raise NoClosedFormError(
            f"volume.file {volume.file}: the runner converted {values.size} voxels, "
            f"expected {width}x{height}x{depth}"
        )
    return values.reshape(depth, height, width)


def _texture_assets(scene: Scene, runner: Path | None = None) -> _Assets:
    volume = scene.volume
    assert isinstance(volume, TextureVolume)
    try:
        bounds = texture_bounds(volume, runner=runner)
    except (SceneError, RunnerNotFoundError) as error:  # an OpenVDB file's world bounds
        raise NoClosedFormError(str(error)) from None
    ramp = bake_gradient(volume.ramp) if volume.ramp is not None else None
    return _Assets(
        voxels=read_voxels(volume, runner), ramp=ramp, bounds=np.array(bounds, dtype=np.float64)
    )


def _bounds(scene: Scene, assets: _Assets) -> tuple[Array, Array]:
    corners = assets.bounds if assets.bounds is not None else scene.volume.bounds
    lo, hi = (np.array(c, dtype=np.float64) for c in corners)
    return lo, hi


def _volume_samples(scene: Scene, points: Array, assets: _Assets) -> tuple[Array, Array]:
    """Extinction (N,) and emitted colour (N, 3) of the volume at world points."""
    volume = scene.volume
    lo, hi = _bounds(scene, assets)
    if isinstance(volume, TextureVolume):
        # shaders/volumes/texture.glsl: normalised coordinates across the bounds, trilinear,
        # clamped to the edge voxels; the value through the ramp, or times the emission colour.
        assert assets.voxels is not None
        value = _linear_filter(assets.voxels, (points - lo) / (hi - lo), repeat=False)
        if assets.ramp is None:
            colour = np.broadcast_to(np.array(volume.emission, dtype=np.float64), (len(value), 3))
            return volume.density * value, colour
        rgba = _read_lut(assets.ramp, value)
        return volume.density * rgba[:, 3], rgba[:, :3]
    p = (points - (lo + hi) / 2) / ((hi - lo) / 2)
    # The runner wraps time * time_scale by the noise period (256) in fp64; noise is periodic.
    offset = np.mod(volume.time * np.array(volume.time_scale, dtype=np.float64), 256.0)
    if volume.kind == "fireball":
        turbulence = _turbulence(p, volume.noise_freq, offset, volume.octaves)
        distance = np.linalg.norm(p, axis=1) + turbulence * volume.noise_amp
        rgba = _lut(volume.gradient, distance * volume.distance_scale)
        return volume.density * rgba[:, 3], rgba[:, :3]
    if volume.kind == "explosion":
        r0, r1, expansion, thickness, cooling, fade_time, t, _ = volume.params
        radius = r1 + (r0 - r1) * math.exp(-t / expansion)
        turbulence = _turbulence(p, volume.noise_freq, offset, volume.octaves)
        d = np.linalg.norm(p, axis=1) - radius + turbulence * volume.noise_amp
        occupancy = np.clip(-d / thickness, 0.0, 1.0)
        temperature = occupancy * math.exp(-t / cooling)
        rgba = _lut(volume.gradient, 1.0 - temperature)
        fade = math.exp(-t / fade_time)
        return volume.density * occupancy * fade * rgba[:, 3], rgba[:, :3]
    if volume.kind == "flame":
        assert assets.noise is not None and assets.profile is not None
        q = p * volume.noise_freq + offset
        turbulence = np.zeros(len(p))
        scale = 1.0
        for _ in range(volume.octaves):
            turbulence += np.abs(_linear_filter(assets.noise, q * scale, repeat=True)) / scale
            scale *= 2.0
        height = 0.5 * (p[:, 1] + 1.0) + turbulence * volume.noise_strength
        uv = np.stack([np.hypot(p[:, 0], p[:, 2]), 1.0 - height], axis=1)
        rgba = _linear_filter(assets.profile, uv, repeat=False)
        return volume.density * rgba[:, 3], rgba[:, :3]
    raise NoClosedFormError(  # pragma: no cover - procedural_reference checks the kind
        f"volume.kind = {volume.kind!r}: not ported to the fp64 integrator"
    )


def _march_fp64(scene: Scene, steps: int, assets: _Assets | None = None) -> Array:
    assets = assets or _Assets()
    lo, hi = _bounds(scene, assets)
    eye, d = camera_rays(scene)
    t0, t1 = box_interval(eye, d, lo, hi)
    span = np.where(t1 > t0, t1 - t0, 0.0).reshape(-1)
    hit = span > 0
    # Only the rays that cross the box are marched, packed once.
    dirs = d.reshape(-1, 3)[hit]
    t_start = t0.reshape(-1)[hit]
    dt = span[hit] / steps
    radiance = np.zeros((len(dt), 3))
    depth = np.zeros(len(dt))
    for k in range(steps):
        t = t_start + (k + 0.5) * dt
        sigma, colour = _volume_samples(scene, eye + t[:, None] * dirs, assets)
        segment = sigma * dt
        radiance += (np.exp(-depth) * -np.expm1(-segment))[:, None] * colour
        depth += segment
    height, width = t0.shape
    total = np.zeros(height * width)
    total[hit] = depth
    image = np.zeros((height * width, 4))
    if scene.render.mode == "absorption":
        image[:, :3] = np.exp(-total)[:, None] * np.array(scene.render.background[:3])
    else:
        image[hit, :3] = radiance
    image[:, 3] = -np.expm1(-total)
    return image.reshape(height, width, 4)


@dataclass
class Converged:
    image: Array
    steps: int
    change: float  # max abs change of the last doubling: the stated tolerance was met


# The procedural volumes, whose shader functions are ported to fp64 here, and every kind the
# fp64 integrator renders: those and the (unlit) texture volumes, read from their files.
PROCEDURAL_KINDS = ("fireball", "explosion", "flame")
INTEGRATED_KINDS = (*PROCEDURAL_KINDS, "texture")


def procedural_reference(
    scene: Scene,
    tolerance: float = 1e-3,
    start: int = 64,
    max_steps: int = 4096,
    assets_dir: Path | None = None,
    runner: Path | None = None,
) -> Converged:
    """A procedural or texture volume's image in fp64, doubling the steps from `start` until no
    channel of any pixel changes by more than `tolerance` (the midpoint rule converges as h^2, so
    the last image is then within about tolerance / 3 of the limit). The flame reads its baked
    profile and noise, made in `assets_dir` as a render makes them; a texture volume reads its
    voxels (TIFF and OpenVDB files through `runner`, default the one `find_runner` finds).

    Emission and absorption only: a scene with [lighting] or [geometry] is a NoClosedFormError
    (the integrator has no scattering and no opaque surfaces). Empty-space skipping does not
    change the image, so it does not matter here."""
    kind = scene.volume.kind
    if kind not in INTEGRATED_KINDS:
        raise NoClosedFormError(
            f"volume.kind = {kind!r}: the fp64 integrator ports " + ", ".join(INTEGRATED_KINDS)
        )
    if scene.lighting is not None:
        raise NoClosedFormError(
            f"volume.kind = {kind!r} with [lighting]: the fp64 integrator renders emission and "
            "absorption only (no scattered light); remove the [lighting] table"
        )
    if scene.geometry is not None:
        raise NoClosedFormError(
            f"volume.kind = {kind!r} with [geometry]: the fp64 integrator has no opaque "
            "surfaces, depth or background images; remove the [geometry] table"
        )
    if kind == "flame":
        assets = _flame_assets(scene, assets_dir)
    elif kind == "texture":
        assets = _texture_assets(scene, runner)
    else:
        assets = _Assets()
    steps = start
    previous = _march_fp64(scene, steps, assets)
    while True:
        steps *= 2
        current = _march_fp64(scene, steps, assets)
        change = float(np.max(np.abs(current - previous)))
        if change <= tolerance or steps >= max_steps:
            return Converged(current, steps, change)
        previous = current
