"""`vkvol stability`: the hard-case suites of the shaders, run on the Vulkan device through the
runner's probe mode (the real shader code on the real driver), each case against an fp64
reference and a stated bound, reported as markdown (issue #4).

Suites: the slab test (signed zeros, planes, ulps, corners, edges, degenerate boxes, denormals,
NaN and Inf, far offsets, and random rays aimed at edges and corners), the integrator (optical
depth to 50, densities to 1e6, 1 to 100,000 steps, sigma * dt down to 1e-8, empty regions,
convergence orders) and Improved Noise (Perlin's reference values, large times).
"""

from __future__ import annotations

import json
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .bake import improved_noise
from .paths import repo_root

F32 = np.float32
FLT_MAX = float(np.finfo(np.float32).max)
# Rays are followed to t = 1e30: the slab test treats |d| < 1e-30 as parallel, so a hit further
# away than that is by definition not a hit (docs/architecture.md).
T_LIMIT = 1e30


@dataclass
class CaseResult:
    suite: str
    case: str
    measured: str
    bound: str
    passed: bool


class ProbeError(Exception):
    pass


def run_probe(
    runner: Path,
    probe: str,
    cases: npt.NDArray[np.float32],
    validation: bool = True,
    device: str | None = None,
) -> npt.NDArray[np.float32]:
    """Run shaders/probes/PROBE.comp.glsl over the rows of `cases` (float32, 4k floats each);
    returns one vec4 of results per case."""
    root = repo_root()
    shaders = root / "shaders"
    cases = np.ascontiguousarray(cases, dtype=F32)
    with tempfile.TemporaryDirectory(prefix="vkvol-probe-") as temporary:
        work = Path(temporary)
        cases.tofile(work / "in.bin")
        args = [
            str(runner),
            "probe",
            str(shaders / "probes" / f"{probe}.comp.glsl"),
            "--input",
            str(work / "in.bin"),
            "--output",
            str(work / "out.bin"),
            "--cases",
            str(len(cases)),
            "--output-bytes",
            str(len(cases) * 16),
            "-I",
            str(shaders / "include"),
            "-I",
            str(shaders),
        ]
        if validation:
            args.append("--validation")
        if device:
            args += ["--device", device]
        done = subprocess.run(args, capture_output=True, text=True, timeout=600)
        if done.returncode != 0:
            raise ProbeError(f"probe {probe} failed (exit {done.returncode}): {done.stderr}")
        info = json.loads(done.stdout.splitlines()[-1])
        if validation and info["validation_messages"] != 0:
            raise ProbeError(f"probe {probe}: {info['validation_messages']} validation messages")
        return np.fromfile(work / "out.bin", dtype=F32).reshape(len(cases), 4)


# ---------------------------------------------------------------------------------------------
# The slab test


def slab_reference(
    o: npt.NDArray[np.float64],
    d: npt.NDArray[np.float64],
    lo: npt.NDArray[np.float64],
    hi: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """fp64 ray / closed box test of fp32 inputs for t in [0, T_LIMIT]; non-finite rays miss."""
    finite = np.all(np.isfinite(o), axis=1) & np.all(np.isfinite(d), axis=1)
    o, d = np.where(finite[:, None], o, 0.0), np.where(finite[:, None], d, 1.0)
    parallel = d == 0.0
    inside = (o >= lo) & (o <= hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - o) / np.where(parallel, 1.0, d)
        t1 = (hi - o) / np.where(parallel, 1.0, d)
    enter = np.where(parallel, -np.inf, np.minimum(t0, t1))
    leave = np.where(parallel, np.inf, np.maximum(t0, t1))
    t_near = np.maximum(enter.max(axis=1), 0.0)
    t_far = np.minimum(leave.min(axis=1), T_LIMIT)
    hit = finite & np.all(inside | ~parallel, axis=1) & (t_near <= t_far)
    return hit, t_near, t_far


def _pack(o: npt.ArrayLike, d: npt.ArrayLike, lo: npt.ArrayLike, hi: npt.ArrayLike) -> np.ndarray:
    rows = [
        np.broadcast_to(np.asarray(v, dtype=F32), (len(np.atleast_2d(o)), 3))
        for v in (o, d, lo, hi)
    ]
    n = len(rows[0])
    packed = np.zeros((n, 16), dtype=F32)
    for k, v in enumerate(rows):
        packed[:, 4 * k : 4 * k + 3] = v
    return packed


def ray_box_cases(rng: np.random.Generator, random_rays: int) -> dict[str, np.ndarray]:
    """Named groups of cases, each (n, 16) float32: origin, dir, box_min, box_max."""
    one_up = np.nextafter(F32(1), F32(np.inf))
    groups: dict[str, list[np.ndarray]] = {}

    def add(
        name: str, o: Sequence[float], d: Sequence[float], lo=(-1, -1, -1), hi=(1, 1, 1)
    ) -> None:
        groups.setdefault(name, []).append(_pack([o], [d], [lo], [hi])[0])

    zeros = (F32(0.0), F32(-0.0))
    for axis in range(3):
        for sx in zeros:
            for sy in zeros:
                for sign in (1.0, -1.0):
                    d = [sx, sy]
                    d.insert(axis, sign)
                    for label, value in (
                        ("inside the slab", 0.3),
                        ("on its min plane", -1.0),
                        ("on its max plane", 1.0),
                        ("one ulp outside", float(one_up)),
                    ):
                        o = [value, value]
                        o.insert(axis, -5.0 * sign)
                        add(f"signed-zero direction, origin {label}", o, d)
    corner = (1.0, 1.0, 1.0)
    for d in ((-1, -1, -1), (1, 1, 1), (-1, 0, 0), (0, -1, 0), (-0.0, -0.0, -1), (1, -1, 0)):
        add("origin on a corner", corner, d)
    add("ray along an edge", (1, 1, 5), (0, 0, -1))
    add("ray along an edge", (-1, 1, -5), (0, -0.0, 1))
    add("ray in a face plane", (1, 0.3, 5), (0, 0, -1))
    add("ray in a face plane", (0.2, -1, -3), (0.1, 0, 1))
    add("zero-thickness box", (-3, 0.1, 0.2), (1, 0, 0), (0, -1, -1), (0, 1, 1))
    add("zero-thickness box", (-3, -2, 0.2), (1, 0.7, 0.05), (0, -1, -1), (0, 1, 1))
    add("origin inside (t_near clamps to 0)", (0.1, 0.2, 0.3), (0.3, -0.5, 0.8))
    add("box behind the ray", (0, 0, 5), (0, 0, 1))
    add("box behind the ray", (3, 3, 3), (0.5, 0.5, 0.7))
    for denormal in (1e-40, -1e-39, 1.4e-45):
        add("denormal direction components", (-5, 0.3, -0.2), (1, denormal, denormal))
        add("denormal direction components", (0.3, -5, 0.2), (-denormal, 1, 0.0))
    nan, inf = float("nan"), float("inf")
    for bad in (nan, inf, -inf):
        add("NaN or Inf in the ray", (bad, 0, 5), (0, 0, -1))
        add("NaN or Inf in the ray", (0, 0, 5), (0, bad, -1))
        add("NaN or Inf in the ray", (0, 0, 5), (bad, bad, bad))
    for offset in (1e4, 1e5, 1e6, 1e7):
        lo = (offset, offset, offset)
        hi = (offset + 1, offset + 1, offset + 1)
        for target in ((0.5, 0.5, 0.5), (0.0, 0.5, 0.5), (1.0, 1.0, 0.5), (0.99, 0.01, 0.5)):
            t = np.add(lo, target)
            add("box offset by 1e4 to 1e7, size 1", (0, 0, 0), t / np.linalg.norm(t), lo, hi)
    # t_near and t_far one ulp apart: rays that just clip a corner of the unit box.
    for k in range(1, 9):
        eps = k * 6e-8
        add("t_near and t_far about one ulp apart", (-5, 1 - eps, 0), (1, 0, 0.2 * eps))
        add("t_near and t_far about one ulp apart", (1 - eps, 5, 1 - eps), (0.0, -1, 0.0))
    packed = {name: np.stack(rows) for name, rows in groups.items()}
    if random_rays:
        packed["random rays aimed at edges and corners"] = random_edge_rays(rng, random_rays)
    return packed


def random_edge_rays(rng: np.random.Generator, n: int) -> np.ndarray:
    """Rays from random origins at points within a few ulps of the boxes' edges and corners."""
    centre = rng.uniform(-10, 10, size=(n, 3))
    half = rng.uniform(0.01, 5, size=(n, 3))
    lo, hi = (centre - half).astype(F32), (centre + half).astype(F32)
    pick = rng.integers(0, 2, size=(n, 3)).astype(bool)
    target = np.where(pick, hi, lo).astype(np.float64)
    # On an edge (one free axis) or at a corner.
    free = rng.integers(-1, 3, size=n)
    for axis in range(3):
        on = free == axis
        target[on, axis] = rng.uniform(lo[on, axis], hi[on, axis])
    ulps = rng.integers(-4, 5, size=(n, 3))
    target = (target.astype(F32) + ulps * np.spacing(np.abs(target).astype(F32))).astype(F32)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    distance = rng.uniform(1, 20, size=(n, 1))
    origin = (target - direction * distance).astype(F32)
    d = (target.astype(np.float64) - origin.astype(np.float64)).astype(F32)
    packed = np.zeros((n, 16), dtype=F32)
    packed[:, 0:3], packed[:, 4:7], packed[:, 8:11], packed[:, 12:15] = origin, d, lo, hi
    return packed


def ray_box_suite(runner: Path, random_rays: int, validation: bool) -> list[CaseResult]:
    rng = np.random.default_rng(20261212)
    groups = ray_box_cases(rng, random_rays)
    everything = np.concatenate(list(groups.values()))
    results = run_probe(runner, "ray_box", everything, validation)
    rows: list[CaseResult] = []
    start = 0
    for name, cases in groups.items():
        out = results[start : start + len(cases)]
        start += len(cases)
        c = cases.astype(np.float64)
        hit, t_near, t_far = slab_reference(c[:, 0:3], c[:, 4:7], c[:, 8:11], c[:, 12:15])
        gpu_hit = out[:, 0] > 0.5
        false_misses = int(np.sum(hit & ~gpu_hit))
        false_hits = int(np.sum(~hit & gpu_hit))
        nan_outputs = int(np.sum(~np.isfinite(out)))
        # Distances of the hits both agree on, relative to max(t, 1); t_far capped like the
        # reference (a ray parallel to every slab it is inside has t_far = FLT_MAX).
        both = hit & gpu_hit
        gpu_far = np.minimum(out[:, 2].astype(np.float64), T_LIMIT)
        t_error = 0.0
        if both.any():
            near_error = np.abs(out[both, 1] - t_near[both]) / np.maximum(t_near[both], 1.0)
            far_error = np.abs(gpu_far[both] - t_far[both]) / np.maximum(t_far[both], 1.0)
            t_error = float(max(near_error.max(), far_error.max()))
        measured = (
            f"{len(cases)} rays, {false_misses} false misses, {nan_outputs} NaN outputs, "
            f"{false_hits} false hits ({false_hits / len(cases):.2e}), t error {t_error:.1e}"
        )
        bound = "0 false misses, 0 NaN, t error <= 1e-5"
        passed = false_misses == 0 and nan_outputs == 0 and t_error <= 1e-5
        if name == "NaN or Inf in the ray":
            bound, passed = "every ray a miss, 0 NaN", passed and not gpu_hit.any()
        if name.startswith("origin inside"):
            bound, passed = bound + ", t_near = 0", passed and bool(np.all(out[:, 1] == 0))
        rows.append(CaseResult("ray-box", name, measured, bound, passed))
    return rows


# ---------------------------------------------------------------------------------------------
# The integrator


def _integrate_case(
    a: float, b: float, c: float, length: float, steps: int, empty: tuple[float, float] = (0, 0)
) -> np.ndarray:
    row = np.zeros(8, dtype=F32)
    row[:4] = (a, b, c, length)
    row[4:6] = empty
    row[6] = np.array([steps], dtype=np.uint32).view(F32)[0]
    return row


def _exact_depth(a: float, b: float, c: float, length: float, empty: tuple[float, float]) -> float:
    def integral(t: float) -> float:
        return a * t + b * t * t / 2 + c * t**3 / 3

    z0, z1 = max(0.0, min(empty[0], length)), max(0.0, min(empty[1], length))
    return integral(length) - (integral(z1) - integral(z0) if z1 > z0 else 0.0)


def integration_suite(runner: Path, validation: bool) -> list[CaseResult]:
    specs: list[tuple[str, tuple, str, float | None]] = []  # name, case args, bar kind, bound
    for tau in (1e-8, 1e-4, 0.1, 1.0, 5.0, 10.0):
        for steps in (1, 10, 100, 1000, 10000):
            specs.append((f"tau = {tau:g}, {steps} steps", (tau, 0, 0, 1.0, steps), "T", 1e-5))
    for tau in (20.0, 50.0):
        for steps in (100, 100000):
            specs.append((f"tau = {tau:g}, {steps} steps", (tau, 0, 0, 1.0, steps), "alive", None))
    specs.append(("density 1e6 over 1e-5, 100 steps", (1e6, 0, 0, 1e-5, 100), "T", 1e-5))
    specs.append(("density 0 everywhere", (0.0, 0, 0, 1.0, 1000), "zero", None))
    specs.append(
        ("an empty region [0.3, 0.7) in sigma = 2", (2.0, 0, 0, 1.0, 1000, (0.3, 0.7)), "T", 1e-5)
    )
    specs.append(("sigma * dt = 1e-8 (opacity)", (1e-4, 0, 0, 1.0, 10000), "opacity", 1e-5))
    specs.append(("sigma * dt = 1e-8, 100,000 steps", (1e-3, 0, 0, 1.0, 100000), "opacity", 1e-5))
    linear = [(f"linear ramp, {n} steps", (0.5, 3.0, 0, 1.0, n), "T", 2e-6) for n in (1, 7, 100)]
    specs += linear
    quadratic_steps = (4, 8, 16, 32)
    for n in quadratic_steps:
        specs.append((f"quadratic ramp, {n} steps", (0.0, 0.0, 3.0, 1.0, n), "order", None))
    cases = np.stack([_integrate_case(*spec[1]) for spec in specs])
    out = run_probe(runner, "integrate", cases, validation).astype(np.float64)
    rows: list[CaseResult] = []
    quadratic_errors: list[float] = []
    for (name, args, kind, bound), result in zip(specs, out, strict=True):
        a, b, c, length, steps = args[:5]
        empty = args[5] if len(args) > 5 else (0.0, 0.0)
        tau = _exact_depth(a, b, c, length, empty)
        transmittance, opacity, depth, not_finite = result
        ok_numbers = not_finite == 0 and np.isfinite(result).all()
        if kind == "T":
            error = abs(transmittance - np.exp(-tau)) / np.exp(-tau)
            rows.append(
                CaseResult(
                    "integrate",
                    name,
                    f"T rel. error {error:.2e}",
                    f"<= {bound:g}",
                    bool(ok_numbers and error <= bound),
                )
            )
        elif kind == "alive":
            # No stall and no underflow: the medium stays, T > 0 and opacity < 1 is not required
            # (1 - 1e-22 is 1 in fp32), but T must be exp(-tau) to 1e-4 relative.
            error = abs(transmittance - np.exp(-tau)) / np.exp(-tau)
            rows.append(
                CaseResult(
                    "integrate",
                    name,
                    f"T = {transmittance:.3e}, rel. error {error:.2e}",
                    "T > 0, rel. error <= 1e-4",
                    bool(ok_numbers and transmittance > 0 and error <= 1e-4),
                )
            )
        elif kind == "zero":
            rows.append(
                CaseResult(
                    "integrate",
                    name,
                    f"T = {transmittance:g}, opacity = {opacity:g}",
                    "T = 1, opacity = 0, no 0/0",
                    bool(ok_numbers and transmittance == 1 and opacity == 0),
                )
            )
        elif kind == "opacity":
            expected = -np.expm1(-tau)
            error = abs(opacity - expected) / expected
            rows.append(
                CaseResult(
                    "integrate",
                    name,
                    f"opacity rel. error {error:.2e}",
                    f"<= {bound:g}",
                    bool(ok_numbers and error <= bound),
                )
            )
        else:  # order
            quadratic_errors.append(abs(depth - tau))
            rows.append(
                CaseResult(
                    "integrate",
                    name,
                    f"tau error {abs(depth - tau):.3e}",
                    "(convergence below)",
                    bool(ok_numbers),
                )
            )
    orders = [
        np.log2(quadratic_errors[k] / quadratic_errors[k + 1])
        for k in range(len(quadratic_errors) - 1)
    ]
    rows.append(
        CaseResult(
            "integrate",
            "midpoint order on the quadratic ramp",
            ", ".join(f"{o:.3f}" for o in orders),
            "2 +- 0.05",
            bool(all(abs(o - 2) <= 0.05 for o in orders)),
        )
    )
    return rows


# ---------------------------------------------------------------------------------------------
# Noise

PERLIN_REFERENCE = (
    ((3.14, 42.0, 7.0), 0.13691995878400012),
    ((-4.2, 10.0, 6.0), 0.14208000000000043),
    ((1.4142, 1.2589, 2.718), -0.1724566381498836),
)


def _turbulence_reference(p: np.ndarray, shift: np.ndarray, octaves: int = 4) -> np.ndarray:
    total = np.zeros(len(p))
    scale = 1.0
    for _ in range(octaves):
        q = p * scale + shift * scale
        total += np.abs(improved_noise(q[:, 0], q[:, 1], q[:, 2])) / scale
        scale *= 2.0
    return total


def noise_suite(runner: Path, validation: bool) -> list[CaseResult]:
    rows: list[CaseResult] = []
    reference_points = np.array([p for p, _ in PERLIN_REFERENCE], dtype=np.float64)
    rng = np.random.default_rng(7)
    random_points = rng.uniform(-50, 50, size=(2000, 3))
    time_scale = np.array([0.3, 0.7, -0.45])
    times = np.array([0.0, 1.0, 1e2, 1e3, 1e4, 1e5])
    turbulence_points = rng.uniform(-2, 2, size=(len(times), 3))
    points = np.concatenate([reference_points, random_points, turbulence_points])
    offsets = np.zeros_like(points)
    # The host wraps time * time_scale by the noise period in fp64, as the runner does.
    offsets[-len(times) :] = np.mod(times[:, None] * time_scale, 256.0)
    cases = np.zeros((len(points), 8), dtype=F32)
    cases[:, 0:3], cases[:, 4:7] = points, offsets
    out = run_probe(runner, "noise", cases, validation).astype(np.float64)
    for (point, value), result in zip(PERLIN_REFERENCE, out[:3], strict=True):
        error = abs(result[0] - value)
        rows.append(
            CaseResult(
                "noise",
                f"noise{point} = {value}",
                f"{result[0]:.9f}, error {error:.1e}",
                "<= 1e-6",
                bool(error <= 1e-6),
            )
        )
    p32 = cases[3 : 3 + len(random_points), 0:3].astype(np.float64)
    expected = improved_noise(p32[:, 0], p32[:, 1], p32[:, 2])
    error = float(np.max(np.abs(out[3 : 3 + len(random_points), 0] - expected)))
    rows.append(
        CaseResult(
            "noise",
            "2000 random points in [-50, 50]^3 against the fp64 port",
            f"max error {error:.1e}",
            "<= 1e-5",
            bool(error <= 1e-5),
        )
    )
    tp = cases[-len(times) :, 0:3].astype(np.float64)
    for k, time in enumerate(times):
        # The fp64 truth has no wrapping: noise is periodic, so the shader must agree with it.
        truth = _turbulence_reference(tp[k : k + 1], time * time_scale)[0]
        got = out[len(points) - len(times) + k, 1]
        error = abs(got - truth)
        rows.append(
            CaseResult(
                "noise",
                f"turbulence at time {time:g}",
                f"error {error:.1e}",
                "<= 1e-3",
                bool(error <= 1e-3),
            )
        )
    return rows


# ---------------------------------------------------------------------------------------------


def run_suites(
    runner: Path, random_rays: int = 1_000_000, validation: bool = True
) -> list[CaseResult]:
    return [
        *ray_box_suite(runner, random_rays, validation),
        *integration_suite(runner, validation),
        *noise_suite(runner, validation),
    ]


def report_markdown(rows: Sequence[CaseResult], device: str) -> str:
    failed = [r for r in rows if not r.passed]
    lines = [
        "# vkvol stability report",
        "",
        f"Device: {device}. {len(rows)} cases, {len(failed)} failed. Each case runs the shader "
        "code on the device (`vkvol-runner probe`) against an fp64 reference.",
        "",
        "| suite | case | measured | bound | result |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        verdict = "pass" if r.passed else "**FAIL**"
        lines.append(f"| {r.suite} | {r.case} | {r.measured} | {r.bound} | {verdict} |")
    return "\n".join(lines) + "\n"
