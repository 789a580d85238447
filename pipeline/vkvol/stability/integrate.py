"""The integrator's hard cases on the device (shaders/probes/integrate.comp.glsl): optical depth
to 50, densities to 1e6, 1 to 100,000 steps, sigma * dt down to 1e-8, empty regions, and the
midpoint rule's order, each against the exact optical depth."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .probe import F32, CaseResult, run_probe

__all__ = ["integration_suite"]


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


Spec = tuple[str, tuple, str, float | None]  # name, case arguments, kind of check, bound


def _specs() -> list[Spec]:
    specs: list[Spec] = []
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
    specs += [(f"linear ramp, {n} steps", (0.5, 3.0, 0, 1.0, n), "T", 2e-6) for n in (1, 7, 100)]
    for n in (4, 8, 16, 32):
        specs.append((f"quadratic ramp, {n} steps", (0.0, 0.0, 3.0, 1.0, n), "order", None))
    return specs


def _judge(name: str, kind: str, bound: float | None, tau: float, result: np.ndarray) -> CaseResult:
    """One case's row: its transmittance, opacity or finiteness against the exact tau."""
    transmittance, opacity, depth, not_finite = result
    finite = bool(not_finite == 0 and np.isfinite(result).all())
    if kind == "T":
        error = abs(transmittance - np.exp(-tau)) / np.exp(-tau)
        measured, bar, passed = f"T rel. error {error:.2e}", f"<= {bound:g}", error <= bound
    elif kind == "alive":
        # No stall and no underflow: the medium stays, T > 0 and opacity < 1 is not required
        # (1 - 1e-22 is 1 in fp32), but T must be exp(-tau) to 1e-4 relative.
        error = abs(transmittance - np.exp(-tau)) / np.exp(-tau)
        measured = f"T = {transmittance:.3e}, rel. error {error:.2e}"
        bar, passed = "T > 0, rel. error <= 1e-4", transmittance > 0 and error <= 1e-4
    elif kind == "zero":
        measured = f"T = {transmittance:g}, opacity = {opacity:g}"
        bar, passed = "T = 1, opacity = 0, no 0/0", transmittance == 1 and opacity == 0
    elif kind == "opacity":
        expected = -np.expm1(-tau)
        error = abs(opacity - expected) / expected
        measured, bar, passed = f"opacity rel. error {error:.2e}", f"<= {bound:g}", error <= bound
    else:  # order: judged over all of them below
        measured, bar, passed = f"tau error {abs(depth - tau):.3e}", "(convergence below)", True
    return CaseResult("integrate", name, measured, bar, bool(finite and passed))


def integration_suite(runner: Path, validation: bool) -> list[CaseResult]:
    specs = _specs()
    cases = np.stack([_integrate_case(*spec[1]) for spec in specs])
    out = run_probe(runner, "integrate", cases, validation).astype(np.float64)
    rows: list[CaseResult] = []
    quadratic_errors: list[float] = []
    for (name, args, kind, bound), result in zip(specs, out, strict=True):
        empty = args[5] if len(args) > 5 else (0.0, 0.0)
        tau = _exact_depth(*args[:4], empty)
        rows.append(_judge(name, kind, bound, tau, result))
        if kind == "order":
            quadratic_errors.append(abs(result[2] - tau))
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
