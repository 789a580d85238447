"""`[render]`: the technique, stepping, jitter, early exit and compositing keys, their defaults,
bad values and conflicts (what classic compositing and the slices technique cannot do)."""

from __future__ import annotations

from typing import Any

import pytest
from support.scenes import (
    ORIGIN,
    assert_refused,
    box_raw,
    only_problem,
    problems,
)
from vkvol.scene import (
    TECHNIQUES,
    parse_scene,
)


def test_render_feature_defaults() -> None:
    render = parse_scene(box_raw()).render
    assert render.technique == "compute"
    assert render.step_mode == "count"
    assert render.step_length == 0.01
    assert render.jitter is False
    assert render.seed == 0
    assert render.early_exit is None, "early exit is off unless set"
    assert render.compositing == "front-to-back"
    assert render.opacity_correction is True
    assert render.fp16 is False
    assert render.reference_step == 0.01
    assert parse_scene(box_raw()).lighting is None


def test_render_features_accepted() -> None:
    raw = box_raw()
    raw["render"].update(
        technique="compute", step_mode="length", step_length=0.05, steps=4096, jitter=True,
        seed=2**32 - 1, early_exit=1, reference_step=0.02,
    )  # fmt: skip
    render = parse_scene(raw).render
    assert (render.step_mode, render.step_length, render.steps) == ("length", 0.05, 4096)
    assert (render.jitter, render.seed) == (True, 2**32 - 1)
    assert render.early_exit == 1.0 and isinstance(render.early_exit, float)
    assert render.reference_step == 0.02


def test_classic_compositing_accepted() -> None:
    raw = box_raw()
    raw["render"].update(compositing="classic", opacity_correction=False, fp16=True)
    render = parse_scene(raw).render
    assert (render.compositing, render.opacity_correction, render.fp16) == ("classic", False, True)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("technique", "raster", 'must be "compute", "fragment" or "slices"'),
        ("technique", 1, 'must be "compute", "fragment" or "slices"'),
        ("step_mode", "fixed", 'must be "count", "length" or "majorant"'),
        ("step_length", 0, "must be > 0"),
        ("step_length", -0.01, "must be > 0"),
        ("step_length", float("inf"), "must be a finite number"),
        ("step_length", "0.01", "must be a number"),
        ("jitter", 1, "must be true or false"),
        ("jitter", "yes", "must be true or false"),
        ("seed", -1, "must be >= 0"),
        ("seed", 2**32, "must be <= 4294967295"),
        ("seed", 1.0, "must be an integer"),
        ("early_exit", 0, "must be > 0"),
        ("early_exit", 1.01, "must be <= 1"),
        ("early_exit", True, "true is not a threshold: give one in (0, 1], or false for none"),
        ("early_exit", float("nan"), "must be a finite number"),
        ("compositing", "back-to-front", 'must be "front-to-back" or "classic"'),
        ("opacity_correction", 0, "must be true or false"),
        ("fp16", "true", "must be true or false"),
        ("reference_step", 0, "must be > 0"),
        ("reference_step", -1, "must be > 0"),
    ],
)
def test_bad_render_feature_values(key: str, value: Any, message: str) -> None:
    raw = box_raw()
    raw["render"][key] = value
    assert_refused(raw, f"render.{key}", message)


@pytest.mark.parametrize(
    ("settings", "line"),
    [
        (
            {"compositing": "classic", "early_exit": 0.99},
            'render.early_exit = 0.99: not with compositing = "classic", which has no early exit',
        ),
        ({"fp16": True}, 'render.fp16 = true: only with compositing = "classic"'),
        (
            {"compositing": "front-to-back", "fp16": True},
            'render.fp16 = true: only with compositing = "classic"',
        ),
        (
            {"opacity_correction": False},
            'render.opacity_correction = false: only with compositing = "classic"',
        ),
    ],
)
def test_render_conflicts_name_the_key(settings: dict[str, Any], line: str) -> None:
    raw = box_raw()
    raw["render"].update(settings)
    assert only_problem(raw) == f"{ORIGIN}: {line}"


def test_render_settings_that_do_not_conflict() -> None:
    raw = box_raw()
    # The defaults, written out, are fine with front-to-back compositing.
    raw["render"].update(opacity_correction=True, fp16=False, early_exit=0.5)
    parse_scene(raw)
    # step_length and reference_step are harmless without the features that read them.
    raw["render"].update(step_length=0.2, reference_step=0.3)
    parse_scene(raw)


def test_render_conflicts_are_all_reported() -> None:
    raw = box_raw()
    raw["render"].update(early_exit=0.9, fp16=True)
    lines = problems(raw, "render.compositing=classic", "render.opacity_correction=false")
    assert lines == [
        f'{ORIGIN}: render.early_exit = 0.9: not with compositing = "classic", which has no '
        "early exit"
    ]
    lines = problems(raw, "render.opacity_correction=false")
    assert lines == [
        f'{ORIGIN}: render.opacity_correction = false: only with compositing = "classic" '
        "(from --set)",
        f'{ORIGIN}: render.fp16 = true: only with compositing = "classic"',
    ]


def test_bad_compositing_hides_no_error_of_its_own() -> None:
    raw = box_raw()
    raw["render"].update(compositing="clasic", fp16=True)
    assert only_problem(raw) == (
        f'{ORIGIN}: render.compositing = "clasic": must be "front-to-back" or "classic"'
    )


def test_conflict_from_set_is_marked() -> None:
    line = only_problem(box_raw(), "render.fp16=true")
    assert line == f'{ORIGIN}: render.fp16 = true: only with compositing = "classic" (from --set)'


@pytest.mark.parametrize("technique", TECHNIQUES)
def test_each_technique_is_accepted(technique: str) -> None:
    raw = box_raw()
    raw["render"]["technique"] = technique
    assert parse_scene(raw).render.technique == technique


@pytest.mark.parametrize(
    ("settings", "line"),
    [
        ({"early_exit": 0.99},
         'render.early_exit = 0.99: not with technique = "slices", which blends every slice'),
        ({"early_exit": 1},
         'render.early_exit = 1: not with technique = "slices", which blends every slice'),
        ({"jitter": True},
         'render.jitter = true: not with technique = "slices", whose samples lie on fixed planes'),
        ({"compositing": "classic"},
         'render.compositing = "classic": not with technique = "slices", which composites by '
         "blending the slices"),
        ({"step_mode": "length"},
         'render.step_mode = "length": not with technique = "slices", whose steps are the slice '
         "count"),
    ],
)  # fmt: skip
def test_what_slices_cannot_do_is_named(settings: dict[str, Any], line: str) -> None:
    raw = box_raw()
    raw["render"].update(technique="slices", **settings)
    assert only_problem(raw) == f"{ORIGIN}: {line}"


def test_the_slice_conflicts_are_all_reported_and_marked_from_set() -> None:
    raw = box_raw()
    raw["render"].update(technique="slices", early_exit=0.9, step_mode="length")
    lines = problems(raw, "render.jitter=true")
    assert [line.split(":")[1].strip() for line in lines] == [
        'render.step_mode = "length"',
        "render.jitter = true",
        "render.early_exit = 0.9",
    ]
    assert lines[1].endswith("(from --set)") and not lines[0].endswith("(from --set)")


def test_what_slices_can_do() -> None:
    raw = box_raw()
    raw["render"].update(
        technique="slices", steps=1000, jitter=False, compositing="front-to-back",
        step_mode="count", step_length=0.5, seed=3,
    )  # fmt: skip
    raw["lighting"] = {"direction": [0, 1, 0], "shadow_steps": 4}
    parse_scene(raw)
    # The fragment technique runs the same marcher as compute: every feature is fine.
    raw["render"].update(
        technique="fragment", jitter=True, step_mode="length", early_exit=0.99,
    )  # fmt: skip
    parse_scene(raw)
    raw["render"].pop("early_exit")
    raw["render"]["compositing"] = "classic"
    parse_scene(raw)
