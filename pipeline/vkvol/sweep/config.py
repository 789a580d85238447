"""A sweep's settings: the command line's, else the scene's `[sweep]` table's, else the defaults."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..scene import SceneError, Sweep, load_scene
from .expand import MAX_SWEEP_POINTS
from .params import Param, parse_param, table_params

__all__ = ["POINTS_DIR", "REFERENCES_DIR", "SweepConfig", "config_from"]

POINTS_DIR = "points"
REFERENCES_DIR = "references"


@dataclass
class SweepConfig:
    scene_path: Path
    out: Path
    params: list[Param]
    zip: bool
    repeat: int
    warm_up: bool
    budget_metric: str
    budget: float
    reference: str
    reference_steps: int
    reference_tolerance: float
    reference_shadow_steps: int = 64
    overrides: list[str] = field(default_factory=list)
    validation: bool = False
    device: str | None = None
    timeout: float | None = None  # the runner's --timeout
    strict: bool = False  # a point with NaN or infinite pixels fails the sweep
    # Where references are cached; default DIR/references. Sweeps of one scene may share one.
    references_dir: Path | None = None
    max_points: int = MAX_SWEEP_POINTS  # more points are refused before any is made

    @property
    def references(self) -> Path:
        return self.out / REFERENCES_DIR if self.references_dir is None else self.references_dir


def config_from(
    scene_path: Path,
    out: Path,
    *,
    params: Sequence[str] = (),
    zip_values: bool = False,
    repeat: int | None = None,
    budget: str | None = None,
    overrides: Sequence[str] = (),
    validation: bool = False,
    device: str | None = None,
    timeout: float | None = None,
    strict: bool = False,
    max_points: int | None = None,
) -> SweepConfig:
    """The sweep's settings: the command line's, else the scene's `[sweep]` table's, else the
    defaults. Raises SceneError naming what is wrong."""
    scene = load_scene(scene_path, overrides)
    table = scene.sweep if scene.sweep is not None else Sweep()
    if params:
        parsed = [parse_param(text) for text in params]
    else:
        parsed = table_params(table.params, f"{scene_path}: sweep.params")
    if repeat is not None and not 1 <= repeat <= 100:
        raise SceneError([f"--repeat {repeat}: must be 1 to 100"])
    ((metric, bound),) = table.budget.items()
    if budget is not None:
        metric, bound = _parse_budget(budget)
    return SweepConfig(
        scene_path=scene_path,
        out=out,
        params=parsed,
        zip=zip_values or table.zip,
        repeat=table.repeat if repeat is None else repeat,
        warm_up=table.warm_up,
        budget_metric=metric,
        budget=bound,
        reference=table.reference,
        reference_steps=table.reference_steps,
        reference_tolerance=table.reference_tolerance,
        reference_shadow_steps=table.reference_shadow_steps,
        overrides=list(overrides),
        validation=validation,
        device=device,
        timeout=timeout,
        strict=strict,
        max_points=MAX_SWEEP_POINTS if max_points is None else max_points,
    )


def _parse_budget(text: str) -> tuple[str, float]:
    metric, sep, value = text.partition("=")
    metric = metric.strip()
    if not sep or metric not in ("flip", "rmse", "max_abs"):
        raise SceneError([f"--budget {text}: expected flip=V, rmse=V or max_abs=V"])
    try:
        bound = float(value)
    except ValueError:
        bound = float("nan")
    if not bound > 0 or bound == float("inf"):
        raise SceneError([f"--budget {text}: the bound must be a positive number"])
    return metric, bound
