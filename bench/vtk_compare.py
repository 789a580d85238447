"""Ray casting a 3D texture: vkvol's techniques against VTK's vtkFixedPointVolumeRayCastMapper.

    .venv/bin/python bench/vtk_compare.py [--sizes 128 256] [--image 512] [--repeat 3] [--rounds 2]
                                          [--tolerance 2.5e-5] [--out bench/out]

Needs `.venv/bin/pip install -r bench/requirements.txt` (VTK 9.7.2) and, for VTK's offscreen
EGL window, these Debian packages (all already on the project's machines, nothing was installed
for this script): libegl1, libegl-mesa0, libgl1-mesa-dri, libgbm1 (libglvnd0 comes with them).

For each volume size N (a deterministic smooth cloud, f32 voxels in [0, 1], written to
OUT/vtk/cloud-N-v1.raw) and the image size, it renders the same emission-absorption scene:

- with vkvol, in one runner process (`--warm-up --repeat R`): the compute and fragment
  marchers at a fixed step of one voxel (`render.step_mode = "length"`), the same two with
  empty-space skipping, and view-aligned slices, as many as the box's depth range over the voxel
  size; the table gives the median `gpu_ms` and the median host time per render (`cpu_ms`);
  then, off the equal sample distance on purpose, compute and fragment at steps of 2 and 4
  voxels, which show how much faster vkvol is at an error still no higher than VTK's;
- with VTK: vtkFixedPointVolumeRayCastMapper at the same sample distance, AutoAdjustSampleDistances
  and LockSampleDistanceToInputSpacing off, ImageSampleDistance 1, trilinear, no shading, the
  camera ours, a warm-up Render() then the median of R timed Render() calls (wall clock);
- both `--rounds` times, interleaved (runner process, VTK renders, runner process, ...): each
  time reported is the least of the rounds' medians, as other work on a shared machine only
  ever adds time;
- the fp64 reference (`vkvol.cpu.reference.integrated_reference`, converged to `--tolerance`),
  cached in OUT/vtk under a key of everything it depends on;

and scores every image against the reference with `vkvol.metrics.compare` (RMSE, max abs and
mean FLIP of the linear RGB, which on a black background is the premultiplied emission). It
writes OUT/vtk.md and, per size, OUT/vtk/compare-N.png (reference, vkvol best, VTK; below them
the error heatmaps on one scale).

How the two renderers are matched (VTK 9.7 sources, Rendering/Volume):
- Voxels: vkvol's bounds are the outer faces of the voxel grid, VTK's points are the voxel
  centres, so VTK's origin is bounds_min + voxel / 2 and its spacing the voxel size. The cloud
  is 0 in the outer half-voxel shell, where vkvol clamps to the edge and VTK casts no ray.
- Transfer function: vkvol's extinction is density * ramp.a(v) with colour ramp.rgb(v), the ramp
  read as the runner reads its 256-entry LUT. VTK composites per sample alpha_s = 1 - (1 -
  a(v))^(d / ScalarOpacityUnitDistance) (UpdateColorTable), so with the unit distance equal to
  the sample distance d and a(v) = 1 - exp(-density * ramp.a(v) * d) each sample has vkvol's
  segment opacity 1 - exp(-sigma d). Both functions go to VTK as 1024 piecewise-linear nodes of
  vkvol's LUT; VTK tabulates them over the data's range (0 to 1) in 32768 entries. Colours are
  at most 1 (VTK stores them in 15-bit fixed point).
- Compositing: VTK adds alpha_s * c * remaining opacity front to back in 15-bit fixed point and
  stops once the remaining opacity is below 255/32767; vkvol marches every sample in fp32.
- Camera: position = eye, focal point = target, view up = up, view angle = fov_y_deg
  (vertical), perspective; VTK casts through pixel centres, row 0 at the bottom (flipped here).
- Read-back: RGBA floats of VTK's 8-bit framebuffer (what VTK shows, `GetRGBAPixelData`), and,
  as a second row, the mapper's own 15-bit ray-cast image before VTK draws it as a texture
  (read from memory: Python gets its address only). VTK draws it on a quad whose texture
  coordinates run from the first to the last texel centre, which resamples it (checked: that
  model, rounded to 8 bits, reproduces the framebuffer to 1/255).
- vkvol's best is the fastest variant whose RMSE, max abs and mean FLIP are all no higher than
  the better VTK image's; the ratio is VTK's Render() time over its GPU time (and host time).

Times on a shared 2-core machine are noisy; only ratios within one run mean much. Not a test.
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import json
import math
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")  # no X server here

import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402
from PIL import Image  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))

from vkvol.cpu.filters import read_lut  # noqa: E402
from vkvol.cpu.reference import integrated_reference  # noqa: E402
from vkvol.files import read_rgba, write_rgba  # noqa: E402
from vkvol.job.build import build_job, job_json  # noqa: E402
from vkvol.job.manifest import read_manifest  # noqa: E402
from vkvol.job.stage import Stager  # noqa: E402
from vkvol.lut import bake_gradient  # noqa: E402
from vkvol.metrics import Errors, compare, linear_to_srgb  # noqa: E402
from vkvol.runner import find_runner  # noqa: E402
from vkvol.scene import Scene, parse_scene  # noqa: E402

Array = npt.NDArray[Any]

# Bump when the cloud generator changes: it is part of the cache keys.
CLOUD_VERSION = 1
BOUNDS = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]
CAMERA = {
    "eye": [2.0, 1.2, 2.8],
    "target": [0.0, 0.0, 0.0],
    "up": [0.0, 1.0, 0.0],
    "fov_y_deg": 36.0,
}
DENSITY = 6.0
# [pos, r, g, b, a]: transparent below 0.12, blue haze, teal, warm orange, a white-hot core.
RAMP = [
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [0.12, 0.05, 0.10, 0.40, 0.0],
    [0.30, 0.10, 0.35, 0.80, 0.25],
    [0.55, 0.20, 0.80, 0.60, 0.50],
    [0.80, 1.00, 0.55, 0.15, 0.80],
    [1.00, 1.00, 0.95, 0.85, 1.00],
]
TF_NODES = 1024
# VTK's fixed-point compositing stops once the remaining opacity is below 255/32767; the
# early-exit variants stop at the same opacity.
EARLY_EXIT = 1.0 - 255.0 / 32767.0
LONGER_STEPS = (2, 4)
METRICS = ("rmse", "max_abs", "flip")  # "equal or lower error" is all three


# ---------------------------------------------------------------------------------------------
# The volume


def cloud(n: int) -> npt.NDArray[np.float32]:
    """A smooth cloud on n^3 voxel centres in BOUNDS, (z, y, x), values in [0, 1]: Gaussian blobs
    (separable, so cheap), modulated by a few smooth plane waves, faded to exactly 0 beyond
    radius 0.9 so that the faces and the half-voxel shell outside the voxel centres are empty."""
    rng = np.random.default_rng(20251212)
    x = (-1.0 + (np.arange(n) + 0.5) * 2.0 / n).astype(np.float32)
    value = np.zeros((n, n, n), dtype=np.float32)
    for _ in range(14):
        direction = rng.normal(size=3)
        centre = direction / np.linalg.norm(direction) * 0.45 * rng.random() ** (1 / 3)
        width = rng.uniform(0.12, 0.26)
        weight = rng.uniform(0.5, 1.0)
        g = [np.exp(-((x - c) ** 2) / (2 * width**2)).astype(np.float32) for c in centre]
        value += weight * (g[2][:, None, None] * g[1][None, :, None] * g[0][None, None, :])
    waves = np.zeros_like(value)
    for _ in range(6):
        k = rng.normal(size=3)
        k *= rng.uniform(5.0, 9.0) / np.linalg.norm(k)
        phase = rng.uniform(0, 2 * math.pi)
        arg = (k[2] * x)[:, None, None] + (k[1] * x)[None, :, None] + (k[0] * x)[None, None, :]
        waves += np.sin(arg + phase).astype(np.float32)
    value *= 1.0 + 0.12 * waves
    r = np.sqrt(x[:, None, None] ** 2 + x[None, :, None] ** 2 + x[None, None, :] ** 2)
    s = np.clip((0.9 - r) / 0.3, 0.0, 1.0)
    value *= s * s * (3 - 2 * s)  # smoothstep: 1 inside radius 0.6, 0 beyond 0.9
    value = np.maximum(value, 0.0)
    return (value / value.max()).astype(np.float32)


def volume_file(out: Path, n: int) -> Path:
    path = out / f"cloud-{n}-v{CLOUD_VERSION}.raw"
    if not path.is_file():
        temporary = path.with_name(f".{path.name}.tmp")
        cloud(n).astype("<f4").tofile(temporary)
        temporary.replace(path)
    return path


# ---------------------------------------------------------------------------------------------
# vkvol


def scene_for(raw_file: Path, n: int, size: int, render: dict[str, Any], **volume: Any) -> Scene:
    raw = {
        "camera": CAMERA,
        "image": {"width": size, "height": size},
        "volume": {
            "kind": "texture",
            "file": str(raw_file),
            "dims": [n, n, n],
            "type": "f32",
            "bounds": BOUNDS,
            "density": DENSITY,
            "ramp": RAMP,
            **volume,
        },
        "render": {"mode": "emission-absorption", "background": [0.0, 0.0, 0.0, 0.0], **render},
    }
    return parse_scene(raw, f"<vtk_compare {n}^3>")


def slice_count(step: float) -> int:
    """The slices technique's count: the box's depth range along the view direction (as the
    runner's make_slices measures it) over the sample distance."""
    eye, target = np.array(CAMERA["eye"]), np.array(CAMERA["target"])
    forward = (target - eye) / np.linalg.norm(target - eye)
    corners = np.array([[BOUNDS[(c >> a) & 1][a] for a in range(3)] for c in range(8)])
    depth = (corners - eye) @ forward
    return math.ceil((depth.max() - depth.min()) / step)


@dataclass
class Variant:
    label: str
    scene: Scene
    gpu_ms: float = math.nan
    cpu_ms: float = math.nan
    samples: int = 0
    image: Array | None = None
    errors: Errors | None = None
    step_voxels: int = 1  # the sample distance in voxels: 1 is VTK's
    rounds_gpu_ms: list[float] = field(default_factory=list)  # the median of each round
    rounds_cpu_ms: list[float] = field(default_factory=list)


def vkvol_variants(raw_file: Path, n: int, size: int) -> list[Variant]:
    step = (BOUNDS[1][0] - BOUNDS[0][0]) / n
    cap = math.ceil(2 * math.sqrt(3) / step) + 4  # the box's diagonal: every ray fits
    length = {"step_mode": "length", "step_length": step, "steps": cap}
    slices = slice_count(step)
    # At VTK's sample distance: each technique plain, with skipping, and with early exit too.
    features: list[tuple[str, dict[str, Any], bool]] = [
        ("", {}, False),
        (" + empty-space skipping", {}, True),
        (" + skipping + early exit", {"early_exit": EARLY_EXIT}, True),
    ]
    return [
        *(
            Variant(
                f"vkvol {technique}{label}",
                scene_for(
                    raw_file,
                    n,
                    size,
                    {"technique": technique, **render, **length},
                    empty_space_skipping=skipping,
                ),
            )
            for label, render, skipping in features
            for technique in ("compute", "fragment")
        ),
        Variant(
            f"vkvol slices ({slices})",
            scene_for(raw_file, n, size, {"technique": "slices", "steps": slices}),
        ),
        # Off the brief's equal sample distance: how far the step can grow before the error
        # reaches VTK's (it grows as the step squared).
        *(
            Variant(
                f"vkvol {technique}, step {k} voxels",
                scene_for(
                    raw_file,
                    n,
                    size,
                    {"technique": technique, **length, "step_length": k * step},
                ),
                step_voxels=k,
            )
            for k in LONGER_STEPS
            for technique in ("compute", "fragment")
        ),
        *(
            Variant(
                f"vkvol fragment + empty-space skipping, step {k} voxels",
                scene_for(
                    raw_file,
                    n,
                    size,
                    {"technique": "fragment", **length, "step_length": k * step},
                    empty_space_skipping=True,
                ),
                step_voxels=k,
            )
            for k in LONGER_STEPS
        ),
    ]


def run_vkvol(variants: list[Variant], work: Path, repeat: int) -> dict[str, Any]:
    """All variants in one job, one runner process: a warm-up render of each, then `repeat`
    timed ones; adds this round's medians to each variant."""
    runner = find_runner()
    merged: dict[str, Any] | None = None
    for index, variant in enumerate(variants):
        job = job_json(
            build_job(
                variant.scene, f"v{index}", Stager(work), assets_dir=work / "assets", runner=runner
            )
        )
        if merged is None:
            merged = {k: v for k, v in job.items() if k != "images"}
            merged["images"] = []
        for key in ("luts", "textures", "pictures"):  # the skip grid is only in some jobs
            if key in job:
                merged.setdefault(key, {}).update(job[key])
        merged["images"] += job["images"]
    assert merged is not None
    (work / "job.json").write_text(json.dumps(merged))
    out = work / "out"
    command = [
        str(runner),
        "render",
        str(work / "job.json"),
        "--out",
        str(out),
        "--warm-up",
        "--repeat",
        str(repeat),
    ]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    wall_s = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"runner failed ({done.returncode}): {done.stderr.strip()}")
    manifest = read_manifest(out)
    for index, variant in enumerate(variants):
        entry = next(e for e in manifest["images"] if e["name"] == f"v{index}")
        variant.rounds_gpu_ms.append(statistics.median(entry["gpu_ms_runs"]))
        variant.rounds_cpu_ms.append(entry["cpu_ms"])
        # Over rounds, the least median: the round least disturbed by other work.
        variant.gpu_ms, variant.cpu_ms = min(variant.rounds_gpu_ms), min(variant.rounds_cpu_ms)
        variant.samples = entry["samples"]
        variant.image = read_rgba(out / entry["exr"])
    manifest["process_wall_s"] = wall_s
    return manifest


# ---------------------------------------------------------------------------------------------
# The fp64 reference, cached


def reference_image(scene: Scene, raw_file: Path, out: Path, tolerance: float) -> tuple[Array, str]:
    # Everything the reference depends on: the voxels, the camera and image, the volume's
    # parameters and the render mode (not the technique nor the step: it is the limit).
    volume = scene.volume.model_dump(mode="json")
    volume["file"] = hashlib.sha256(raw_file.read_bytes()).hexdigest()
    key_data = {
        "camera": scene.camera.model_dump(mode="json"),
        "image": scene.image.model_dump(mode="json"),
        "volume": volume,
        "mode": scene.render.mode,
        "tolerance": tolerance,
        "reference_version": 1,
    }
    key = hashlib.sha256(json.dumps(key_data, sort_keys=True).encode()).hexdigest()[:16]
    path = out / f"reference-{key}.exr"
    meta = path.with_suffix(".json")
    if path.is_file() and meta.is_file():
        return read_rgba(path), json.loads(meta.read_text())["how"] + " (cached)"
    start = time.perf_counter()
    converged = integrated_reference(scene, tolerance=tolerance, max_steps=8192)
    seconds = time.perf_counter() - start
    how = (
        f"fp64, {converged.steps} steps per ray, last doubling changed {converged.change:.1e} "
        f"(tolerance {tolerance:g}), {seconds:.0f} s"
    )
    image = converged.image.astype(np.float32)
    write_rgba(path, image)
    meta.write_text(json.dumps({"how": how, "key": key_data}, indent=1))
    return image, how


# ---------------------------------------------------------------------------------------------
# VTK


def transfer_functions(step: float) -> tuple[Any, Any]:
    """vkvol's ramp as VTK's colour and (per-sample, unit distance = step) opacity functions."""
    import vtk  # noqa: PLC0415

    v = np.linspace(0.0, 1.0, TF_NODES)
    rgba = read_lut(bake_gradient(RAMP), v)
    colour, opacity = vtk.vtkColorTransferFunction(), vtk.vtkPiecewiseFunction()
    for value, (r, g, b, a) in zip(v, rgba, strict=True):
        colour.AddRGBPoint(float(value), float(r), float(g), float(b))
        opacity.AddPoint(float(value), float(-math.expm1(-DENSITY * a * step)))
    return colour, opacity


class VtkRenderer:
    """The VTK side: the volume, vtkFixedPointVolumeRayCastMapper and an offscreen EGL window,
    set up and rendered once (the warm-up: tables, the space-leaping min-max volume, GL)."""

    def __init__(self, voxels: npt.NDArray[np.float32], n: int, size: int) -> None:
        import vtk  # noqa: PLC0415
        from vtk.util import numpy_support  # noqa: PLC0415

        self.size = size
        self.step = step = (BOUNDS[1][0] - BOUNDS[0][0]) / n
        data = vtk.vtkImageData()
        data.SetDimensions(n, n, n)
        data.SetSpacing(step, step, step)
        data.SetOrigin(*(lo + step / 2 for lo in BOUNDS[0]))  # VTK's points: the voxel centres
        scalars = numpy_support.numpy_to_vtk(voxels.reshape(-1), deep=True)  # x fastest, as ours
        data.GetPointData().SetScalars(scalars)

        mapper = vtk.vtkFixedPointVolumeRayCastMapper()
        mapper.SetInputData(data)
        mapper.SetBlendModeToComposite()
        mapper.AutoAdjustSampleDistancesOff()
        mapper.LockSampleDistanceToInputSpacingOff()
        mapper.SetSampleDistance(step)
        mapper.SetImageSampleDistance(1.0)
        mapper.SetMinimumImageSampleDistance(1.0)
        mapper.SetMaximumImageSampleDistance(1.0)
        mapper.SetInteractiveSampleDistance(step)
        mapper.IntermixIntersectingGeometryOff()

        colour, opacity = transfer_functions(step)
        prop = vtk.vtkVolumeProperty()
        prop.SetColor(colour)
        prop.SetScalarOpacity(opacity)
        prop.SetScalarOpacityUnitDistance(step)
        prop.SetInterpolationTypeToLinear()
        prop.ShadeOff()
        volume = vtk.vtkVolume()
        volume.SetMapper(mapper)
        volume.SetProperty(prop)

        window = vtk.vtkRenderWindow()
        window.SetOffScreenRendering(1)
        window.SetSize(size, size)
        window.SetAlphaBitPlanes(1)
        window.SetMultiSamples(0)
        renderer = vtk.vtkRenderer()
        renderer.SetBackground(0.0, 0.0, 0.0)
        renderer.SetBackgroundAlpha(0.0)
        window.AddRenderer(renderer)
        renderer.AddVolume(volume)
        camera = renderer.GetActiveCamera()
        camera.ParallelProjectionOff()
        camera.SetPosition(*CAMERA["eye"])
        camera.SetFocalPoint(*CAMERA["target"])
        camera.SetViewUp(*CAMERA["up"])
        camera.SetViewAngle(CAMERA["fov_y_deg"])  # vertical: UseHorizontalViewAngle is off
        camera.SetClippingRange(0.1, 20.0)  # rays are clipped to the volume anyway

        window.Render()  # the warm-up
        if window.GetClassName() != "vtkEGLRenderWindow" and not os.environ.get("DISPLAY"):
            raise SystemExit(f"VTK opened a {window.GetClassName()}, expected vtkEGLRenderWindow")
        self.vtk, self.numpy_support = vtk, numpy_support
        self.mapper, self.window = mapper, window
        self.threads = mapper.GetNumberOfThreads()
        self.version = vtk.vtkVersion.GetVTKVersion()
        self._check_step()

    def _check_step(self) -> None:
        if abs(self.mapper.GetSampleDistance() - self.step) > 1e-9 * self.step:
            raise SystemExit(
                f"VTK changed the sample distance to {self.mapper.GetSampleDistance()}"
            )

    def time(self, repeat: int) -> tuple[list[float], list[float]]:
        """`repeat` timed Render() calls: wall ms, and the mapper's own TimeToDraw in ms."""
        runs, draws = [], []
        for _ in range(repeat):
            start = time.perf_counter()
            self.window.Render()
            runs.append((time.perf_counter() - start) * 1e3)
            draws.append(self.mapper.GetTimeToDraw() * 1e3)
        self._check_step()
        return runs, draws

    def framebuffer(self) -> Array:
        """RGBA floats of the 8-bit framebuffer (what VTK shows), row 0 at the top."""
        size = self.size
        pixels = self.vtk.vtkFloatArray()
        self.window.GetRGBAPixelData(0, 0, size - 1, size - 1, 0, pixels)  # the back buffer
        return self.numpy_support.vtk_to_numpy(pixels).reshape(size, size, 4)[::-1].copy()

    def raycast_image(self) -> Array:
        """The mapper's 15-bit premultiplied RGBA ray-cast image of the last render, placed in the
        viewport (its pixel (x, y) is cast through viewport pixel origin + (x, y)), row 0 at the
        top. GetImage() is wrapped as an address string ("_<hex>_p_void"): read it there."""
        image, size = self.mapper.GetRayCastImage(), self.size
        memory, in_use = image.GetImageMemorySize(), image.GetImageInUseSize()
        origin, viewport = image.GetImageOrigin(), image.GetImageViewportSize()
        if tuple(viewport) != (size, size):
            raise SystemExit(f"VTK's ray-cast viewport is {viewport}, expected {size}x{size}")
        address = int(image.GetImage().split("_")[1], 16)
        count = memory[0] * memory[1] * 4
        raw = np.ctypeslib.as_array((ctypes.c_ushort * count).from_address(address))
        raw = raw.reshape(memory[1], memory[0], 4)[: in_use[1], : in_use[0]].astype(np.float32)
        placed = np.zeros((size, size, 4), dtype=np.float32)
        placed[origin[1] : origin[1] + in_use[1], origin[0] : origin[0] + in_use[0]] = raw / 32767
        return placed[::-1].copy()


# ---------------------------------------------------------------------------------------------
# Output


def srgb8(image: Array) -> npt.NDArray[np.uint8]:
    return (linear_to_srgb(image[..., :3]) * 255 + 0.5).astype(np.uint8)


def heat(error: Array, scale: float) -> npt.NDArray[np.uint8]:
    x = np.clip(error / scale, 0.0, 1.0) if scale > 0 else np.zeros_like(error)
    rgb = np.stack([np.clip(3 * x, 0, 1), np.clip(3 * x - 1, 0, 1), np.clip(3 * x - 2, 0, 1)], -1)
    return (rgb * 255 + 0.5).astype(np.uint8)


def side_by_side(reference: Array, best: Array, vtk_image: Array, path: Path) -> float:
    """Reference | vkvol best | VTK, and below the two error heatmaps (max abs rgb error, one
    scale: black 0, white the larger of the two maxima). Returns the scale."""
    errors = [np.abs(img[..., :3] - reference[..., :3]).max(-1) for img in (best, vtk_image)]
    scale = float(max(e.max() for e in errors))
    size, gap = reference.shape[0], 8
    canvas = np.full((2 * size + gap, 3 * size + 2 * gap, 3), 40, dtype=np.uint8)
    for column, img in enumerate((reference, best, vtk_image)):
        canvas[:size, column * (size + gap) : column * (size + gap) + size] = srgb8(img)
    for column, error in zip((1, 2), errors, strict=True):
        x = column * (size + gap)
        canvas[size + gap :, x : x + size] = heat(error, scale)
    Image.fromarray(canvas, "RGB").save(path)
    return scale


def fmt_errors(e: Errors) -> str:
    return f"{e.rmse:.2e} | {e.max_abs:.2e} | {e.flip:.4f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[128, 256])
    parser.add_argument("--image", type=int, default=512, help="image width and height")
    parser.add_argument("--repeat", type=int, default=3, help="timed renders per round")
    parser.add_argument(
        "--rounds",
        type=int,
        default=2,
        help="rounds of (one runner process, VTK renders), interleaved; each time reported is "
        "the least of the rounds' medians",
    )
    parser.add_argument("--tolerance", type=float, default=2.5e-5, help="the reference's")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out")
    args = parser.parse_args()
    data_dir = args.out / "vtk"
    data_dir.mkdir(parents=True, exist_ok=True)
    command = (
        f"bench/vtk_compare.py --sizes {' '.join(map(str, args.sizes))} --image {args.image} "
        f"--repeat {args.repeat} --rounds {args.rounds} --tolerance {args.tolerance:g}"
    )
    sections: list[str] = []
    device = vtk_info = ""
    for n in args.sizes:
        print(f"== {n}^3 voxels, {args.image}x{args.image}", flush=True)
        raw_file = volume_file(data_dir, n)
        voxels = np.fromfile(raw_file, dtype="<f4").reshape(n, n, n)
        variants = vkvol_variants(raw_file, n, args.image)
        work = data_dir / f"work-{n}"
        work.mkdir(exist_ok=True)
        vtk_renderer = VtkRenderer(voxels, n, args.image)
        vtk_info = f"VTK {vtk_renderer.version}, {vtk_renderer.threads} threads"
        vtk_rounds: list[tuple[float, float]] = []
        loads = []
        for round_ in range(args.rounds):
            loads.append(os.getloadavg()[0])
            manifest = run_vkvol(variants, work, args.repeat)
            runs, draws = vtk_renderer.time(args.repeat)
            vtk_rounds.append((statistics.median(runs), statistics.median(draws)))
            print(f"  round {round_ + 1}: load {loads[-1]:.2f}", flush=True)
            for v in variants:
                print(f"    {v.label}: {v.rounds_gpu_ms[-1]:.1f} ms GPU", flush=True)
            print(f"    VTK: {vtk_rounds[-1][0]:.1f} ms Render() ({vtk_info})", flush=True)
        device = f"{manifest['device']['name']} ({manifest['device']['driver_info']})"
        vtk_ms = min(r[0] for r in vtk_rounds)
        vtk_draw_ms = min(r[1] for r in vtk_rounds)
        framebuffer, raycast = vtk_renderer.framebuffer(), vtk_renderer.raycast_image()
        del vtk_renderer
        print("  reference ...", flush=True)
        reference, how = reference_image(variants[0].scene, raw_file, data_dir, args.tolerance)
        print(f"  reference: {how}", flush=True)
        for v in variants:
            assert v.image is not None
            v.errors = compare(reference, v.image, "hdr")
        vtk_errors = compare(reference, framebuffer, "hdr")
        raycast_errors = compare(reference, raycast, "hdr")
        # vkvol's best: the fastest variant at equal or lower error (RMSE, max abs and FLIP) than
        # better of VTK's two images (its ray-cast one; the displayed one is worse).
        bar = {m: min(getattr(e, m) for e in (vtk_errors, raycast_errors)) for m in METRICS}
        ok = [v for v in variants if all(getattr(v.errors, m) <= bar[m] for m in METRICS)]
        same = [v for v in variants if v.step_voxels == 1]
        best = min([v for v in ok if v.step_voxels == 1] or same, key=lambda v: v.gpu_ms)
        best_any = min(ok or variants, key=lambda v: v.gpu_ms)
        ratio = vtk_ms / best.gpu_ms
        ratio_host = vtk_ms / best.cpu_ms
        png = data_dir / f"compare-{n}.png"
        scale = side_by_side(reference, best.image, framebuffer, png)
        lines = [
            f"### {n}³ voxels, {args.image}×{args.image}, sample distance {2 / n:g} (one voxel)",
            "",
            "| renderer / technique | median ms | host ms per render | samples | "
            "RMSE | max abs | mean FLIP |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for v in variants:
            assert v.errors is not None
            mark = " **(best)**" if v is best else " **(best, any step)**" if v is best_any else ""
            lines.append(
                f"| {v.label}{mark} | {v.gpu_ms:.1f} | {v.cpu_ms:.1f} | {v.samples / 1e6:.2f} M "
                f"| {fmt_errors(v.errors)} |"
            )
        lines.append(
            f"| VTK fixed-point ray cast, Render() | {vtk_ms:.1f} | "
            f"{vtk_draw_ms:.1f} (TimeToDraw) | | {fmt_errors(vtk_errors)} |"
        )
        lines.append(
            f"| VTK, its 15-bit ray-cast image before display | | | | "
            f"{fmt_errors(raycast_errors)} |"
        )
        verdict = (
            "the fastest at VTK's sample distance with RMSE, max abs and FLIP no higher than "
            "either VTK "
            "image's"
            if best in ok
            else "NONE at VTK's sample distance had errors no higher than VTK's: the fastest"
        )
        lines += [
            "",
            f"Speed ratio VTK Render() / vkvol best ({best.label}, {verdict}): "
            f"**{ratio:.2f}×** on GPU "
            f"time, {ratio_host:.2f}× on host time per render. Reference: {how}. "
            f"Runner process for all variants (last round): "
            f"{manifest['process_wall_s']:.1f} s wall. "
            f"Round medians (ms), {best.label}: "
            f"{', '.join(f'{t:.0f}' for t in best.rounds_gpu_ms)}; VTK Render(): "
            f"{', '.join(f'{t:.0f}' for t, _ in vtk_rounds)}; load average at each round's "
            f"start: {', '.join(f'{x:.2f}' for x in loads)}. "
            f"Images: `{png.relative_to(args.out)}` (heatmap white = {scale:.3g}).",
            "",
        ]
        if best_any is not best:
            lines[-1:-1] = [
                "",
                f"At a longer step, the error still no higher than VTK's: {best_any.label}, "
                f"**{vtk_ms / best_any.gpu_ms:.2f}×** faster than VTK on GPU time "
                f"({vtk_ms / best_any.cpu_ms:.2f}× on host time).",
            ]
        print("\n".join(lines), flush=True)
        sections += lines
    header = [
        "# vkvol against VTK's vtkFixedPointVolumeRayCastMapper",
        "",
        f"Measured by `{command}`. vkvol on {device}: median `gpu_ms` of the repeats after a "
        "warm-up render, all techniques in one runner process, and the median host time of one "
        f"render (`cpu_ms`: submit, wait, read back). {vtk_info} on the same CPU cores (software "
        "ray casting; the EGL window only displays the image): median wall clock of Render() "
        "after a warm-up render, and the mapper's own TimeToDraw. The rounds (a runner process, "
        "then the VTK renders) interleave the two, and each time is the least of the rounds' "
        "medians, the round least disturbed by other work on the machine. Errors against the fp64 "
        "reference (vkvol's semantics: trilinear voxels, the ramp's LUT, the exact "
        "emission-absorption integral), linear RGB on black, i.e. the premultiplied emission; "
        "FLIP is HDR-FLIP.",
        "",
        "Matched: the same voxels at the same centres, the same sample distance (one voxel; VTK's "
        "automatic sample distances off, ImageSampleDistance 1, LockSampleDistanceToInputSpacing "
        "off), the same camera (position, focal point, view up, vertical view angle, "
        "perspective), the ramp's colour and per-sample opacity 1 - exp(-density ramp.a(v) d) "
        "as VTK nodes with ScalarOpacityUnitDistance = d, trilinear interpolation, no shading, "
        "black background. VTK's image is read back from its 8-bit framebuffer (its second row: "
        "the 15-bit ray-cast image before display); vkvol's EXRs are fp32. VTK displays its "
        "ray-cast image as a texture whose coordinates run from the first to the last texel "
        "centre (vtkOpenGLRayCastImageDisplayHelper), so the displayed image is resampled, "
        "stretched by in_use / (in_use - 1) about its centre (up to half a pixel off at the "
        "edges, and blurred), then rounded to 8 bits: that, not its ray casting, is most of the "
        "displayed image's error. Slices sample the view-depth planes, so their steps along "
        "oblique rays are longer than one voxel. The early-exit variants stop at VTK's "
        "threshold (opacity 1 - 255/32767); empty-space skipping gives the same image. The rows "
        '"step k voxels" leave the equal sample distance on purpose: vkvol\'s error at one voxel '
        "is far below VTK's, so they show the speed at equal error; the speed ratio in bold is "
        "at the equal sample distance.",
        "",
    ]
    (args.out / "vtk.md").write_text("\n".join(header + sections) + "\n")
    print(f"written {args.out / 'vtk.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
