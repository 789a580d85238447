"""`vkvol validate`'s test cases on lavapipe: the negative cases of tests/data/validate/expect_fail
(each `NAME.expect_fail` folder says in its expect.toml the status and message it must give),
golden references chosen per driver, goldens rewritten only when asked, the watchdog that
reports a timeout and goes on, the SPIR-V budget with its change since the last run, the
determinism check, the reports CI reads, and the review page as a browser shows it."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import time
import tomllib
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from support.browser import page_report
from support.paths import DATA, REPO_ROOT
from support.runner import run_cli
from vkvol.files import read_rgba
from vkvol.validate.cases import Case, CaseFile, driver_key, load_case, reference_for
from vkvol.validate.golden import _same

CASES = DATA / "validate" / "cases"
EXPECT_FAIL = DATA / "validate" / "expect_fail"
NEGATIVE = sorted(EXPECT_FAIL.glob("*.expect_fail"))


def validate(tmp_path: Path, *args: str | Path, runner: Path) -> tuple[Any, dict[str, Any]]:
    """Run `vkvol validate ARGS` with a JSON report and a history of its own; the completed
    process and the report."""
    report = tmp_path / "report.json"
    done = run_cli("validate", *args, "--json", report, "--history", tmp_path / "history.json",
                   runner=runner)  # fmt: skip
    assert report.is_file(), done.describe()
    return done, json.loads(report.read_text())


def test_the_negative_corpus_covers_what_it_must() -> None:
    names = {folder.name.removesuffix(".expect_fail") for folder in NEGATIVE}
    assert names >= {
        "syntax_error", "include_error", "interface_mismatch", "nan", "endless_loop",
        "slow_loop", "golden_mismatch", "budget",
    }  # fmt: skip


@pytest.mark.parametrize("folder", NEGATIVE, ids=[f.name for f in NEGATIVE])
def test_each_expected_failure_gives_its_status_and_message(
    runner: Path, tmp_path: Path, folder: Path
) -> None:
    expect = tomllib.loads((folder / "expect.toml").read_text())
    out = tmp_path / "review"
    started = time.monotonic()
    done, report = validate(tmp_path, folder, "--out", out, *expect.get("args", []), runner=runner)
    elapsed = time.monotonic() - started
    assert done.returncode == 1, done.describe()
    verdicts = [v for v in report["files"] + report["cases"] if v["status"] != "pass"]
    assert len(verdicts) == 1, verdicts
    (verdict,) = verdicts
    assert verdict["status"] == expect["status"], verdict
    assert expect["message"] in verdict["message"], verdict["message"]
    assert expect["message"].splitlines()[0] in done.stdout
    if "seconds" in expect:
        assert verdict["seconds"] <= expect["seconds"], verdict
        assert elapsed <= expect["seconds"] + 10, elapsed  # the CLI's own start and stop
    if "heatmap" in expect:
        found = list(out.glob(f"cases/*/{expect['heatmap']}"))
        assert len(found) == 1, list(out.rglob("*.png"))
        (image,) = [i for i in verdict["images"] if i["status"] == "fail"]
        assert set(image["files"]) == {"render", "reference", "heatmap"}


def test_good_cases_pass_deterministically_with_the_driver_s_own_references(
    runner: Path, tmp_path: Path
) -> None:
    """fireball-steps's 16-step image has a lavapipe variant beside a generic reference that is
    black and an nvidia one that is white: only reading the lavapipe variant passes."""
    junit = tmp_path / "junit.xml"
    done, report = validate(tmp_path, CASES, "--repeat-determinism", "--junit", junit,
                            runner=runner)  # fmt: skip
    assert done.returncode == 0, done.describe()
    cases = {Path(c["case"]).name: c for c in report["cases"]}
    assert set(cases) == {"fireball-steps", "user-sphere"}
    images = {i["name"]: i for i in cases["fireball-steps"]["images"]}
    assert Path(images["fireball.steps-16"]["reference"]).name == "fireball.steps-16.lavapipe.exr"
    assert Path(images["fireball.steps-48"]["reference"]).name == "fireball.steps-48.exr"
    assert all(c["driver"] == "lavapipe" for c in cases.values())
    assert all(i["mean_flip"] == 0.0 for c in cases.values() for i in c["images"])
    suites = ElementTree.parse(junit).getroot().findall("testsuite")
    counts = [(s.get("tests"), s.get("failures"), s.get("errors")) for s in suites]
    assert counts == [("0", "0", "0"), ("2", "0", "0")], counts


def _case(tmp_path: Path, refs: list[str]) -> Case:
    folder = tmp_path / "case"
    (folder / "ref").mkdir(parents=True)
    for name in refs:
        (folder / "ref" / name).write_bytes(b"")
    return Case(folder, CaseFile(scene="scene.toml"), folder / "scene.toml", [])


def test_references_are_chosen_per_driver_with_a_fallback(tmp_path: Path) -> None:
    assert driver_key("llvmpipe") == "lavapipe"
    assert driver_key("NVIDIA") == "nvidia"
    assert driver_key("Intel open-source Mesa driver") == "intel-open-source-mesa-driver"
    case = _case(tmp_path, ["a.exr", "a.nvidia.exr", "b.lavapipe.exr"])
    assert reference_for(case, "a", "nvidia") == case.ref_dir / "a.nvidia.exr"
    assert reference_for(case, "a", "lavapipe") == case.ref_dir / "a.exr"
    assert reference_for(case, "b", "lavapipe") == case.ref_dir / "b.lavapipe.exr"
    assert reference_for(case, "b", "nvidia") is None


def test_a_timeout_is_reported_and_the_next_case_still_runs(runner: Path, tmp_path: Path) -> None:
    slow = tmp_path / "a-slow"
    shutil.copytree(EXPECT_FAIL / "slow_loop.expect_fail", slow)
    shutil.copytree(CASES / "user-sphere", tmp_path / "b-sphere")
    junit = tmp_path / "junit.xml"
    done, report = validate(tmp_path, tmp_path, "--timeout", "2", "--junit", junit, runner=runner)
    assert done.returncode == 1, done.describe()
    statuses = {Path(c["case"]).name: (c["status"], c["seconds"]) for c in report["cases"]}
    assert statuses["a-slow"][0] == "timeout" and statuses["a-slow"][1] <= 2 + 5, statuses
    assert statuses["b-sphere"][0] == "pass", statuses
    assert f"TIMEOUT {slow} (case" in done.stdout
    suites = ElementTree.parse(junit).getroot().findall("testsuite")
    cases_suite = suites[-1]
    assert (cases_suite.get("tests"), cases_suite.get("failures"), cases_suite.get("errors")) == (
        "2", "0", "1",
    )  # fmt: skip
    error = cases_suite.find("testcase/error")
    assert error is not None and error.get("type") == "timeout"


def test_goldens_are_rewritten_only_when_asked(runner: Path, tmp_path: Path) -> None:
    case = tmp_path / "sphere"
    shutil.copytree(CASES / "user-sphere", case)
    shutil.rmtree(case / "ref")
    done, report = validate(tmp_path, case, runner=runner)
    assert done.returncode == 1, done.describe()
    assert "no golden reference" in report["cases"][0]["message"]
    assert "make it with --update-goldens" in done.stdout
    assert not (case / "ref").exists()  # nothing written without --update-goldens
    done, report = validate(tmp_path, case, "--update-goldens", runner=runner)
    assert done.returncode == 0, done.describe()
    assert report["cases"][0]["updated"] == [str(case / "ref" / "scene.exr")]
    assert f"updated {case / 'ref' / 'scene.exr'}" in done.stdout
    golden = read_rgba(case / "ref" / "scene.exr")
    assert np.array_equal(golden, read_rgba(CASES / "user-sphere" / "ref" / "scene.exr"))
    done, _ = validate(tmp_path, case, runner=runner)
    assert done.returncode == 0, done.describe()
    # A mismatch is not rewritten by a plain run, and --update-goldens replaces it.
    mismatch = tmp_path / "mismatch"
    shutil.copytree(EXPECT_FAIL / "golden_mismatch.expect_fail", mismatch)
    before = (mismatch / "ref" / "scene.exr").read_bytes()
    assert validate(tmp_path, mismatch, runner=runner)[0].returncode == 1
    assert (mismatch / "ref" / "scene.exr").read_bytes() == before
    assert validate(tmp_path, mismatch, "--update-goldens", runner=runner)[0].returncode == 0
    assert validate(tmp_path, mismatch, runner=runner)[0].returncode == 0
    # An image with NaN pixels is never made a golden.
    nan = tmp_path / "nan"
    shutil.copytree(EXPECT_FAIL / "nan.expect_fail", nan)
    done, report = validate(tmp_path, nan, "--update-goldens", runner=runner)
    assert done.returncode == 1 and "not written as the golden" in done.stdout, done.describe()
    assert not (nan / "ref").exists()


def test_the_budget_records_its_change_since_the_last_run(runner: Path, tmp_path: Path) -> None:
    case = tmp_path / "budget"
    shutil.copytree(EXPECT_FAIL / "budget.expect_fail", case)
    first = validate(tmp_path, case, runner=runner)[1]["cases"][0]
    (size,) = first["pipelines"]
    assert size["previous_instructions"] is None
    assert "(no earlier run recorded)" in first["message"]
    # More work in the volume function: more instructions than the last run, and said so.
    source = case / "soft_sphere.glsl"
    more = "offset = offset + 0.01 * sin(offset * 7.0);\n  return VolumeSample("
    source.write_text(source.read_text().replace("return VolumeSample(", more))
    done, report = validate(tmp_path, case, runner=runner)
    (grown,) = report["cases"][0]["pipelines"]
    assert grown["previous_instructions"] == size["instructions"]
    assert grown["instructions"] > size["instructions"]
    added = grown["instructions"] - size["instructions"]
    assert f"+{added} instructions since the last run" in done.stdout, done.stdout


def test_a_difference_between_renders_is_found_to_the_bit() -> None:
    image = np.random.default_rng(1).random((8, 8, 4)).astype(np.float32)
    assert _same(image, image.copy()) == (0, 0.0)
    other = image.copy()
    other[3, 4, 1] = np.nextafter(other[3, 4, 1], np.float32(2))
    pixels, largest = _same(image, other)
    assert pixels == 1 and 0 < largest < 1e-6
    nan = image.copy()
    nan[0, 0, 0] = np.nan
    assert _same(nan, nan.copy()) == (0, 0.0)  # the same NaN bits are the same image


def test_github_annotations_place_case_failures(runner: Path, tmp_path: Path) -> None:
    mismatch = EXPECT_FAIL / "golden_mismatch.expect_fail"
    include = EXPECT_FAIL / "include_error.expect_fail"
    done = run_cli("validate", mismatch, include, "--format", "github", "--history",
                   tmp_path / "h.json", runner=runner)  # fmt: skip
    assert done.returncode == 1, done.describe()
    lines = done.stdout.splitlines()
    assert any(
        line.startswith(
            f"::error file={mismatch / 'case.toml'},line=1,title=vkvol test case::scene: mean FLIP"
        )
        for line in lines
    ), lines
    assert any(f"file={include / 'lighting.glsl'},line=3," in line for line in lines), lines
    assert lines[-1].startswith("::notice title=vkvol validate::1 module(s): 0 passed, 1 failed")
    assert "1 case(s): 0 passed, 1 failed, 0 timed out, 0 crashed" in lines[-1]


def test_the_review_page_shows_each_failing_case_in_a_browser(runner: Path, tmp_path: Path) -> None:
    out = tmp_path / "review"
    done, _ = validate(tmp_path, EXPECT_FAIL / "golden_mismatch.expect_fail", CASES / "user-sphere",
                       "--out", out, runner=runner)  # fmt: skip
    assert done.returncode == 1, done.describe()
    shown = page_report(out / "index.html")
    assert shown["summary"].startswith("2 case(s): 1 passed, 1 failed")
    assert shown["sections"] == ["fail"]
    images = shown["images"]
    assert [Path(i["src"]).name for i in images] == [
        "scene.render.png", "scene.reference.png", "scene.heatmap.png",
    ]  # fmt: skip
    assert all(i["loaded"] and i["width"] == 48 for i in images), images
    assert "mean FLIP" in shown["text"] and "tolerance.mean_flip" in shown["text"]
    assert "user-sphere" in shown["text"]  # listed among the cases that passed


def test_a_bad_case_file_is_a_usage_error_naming_the_key(runner: Path, tmp_path: Path) -> None:
    case = tmp_path / "case"
    shutil.copytree(CASES / "user-sphere", case)
    (case / "case.toml").write_text('scene = "scene.toml"\n[tolerance]\nmean_fip = 0.1\n')
    done = run_cli("validate", case, runner=runner)
    assert done.returncode == 2, done.describe()
    assert f"{case / 'case.toml'}: tolerance.mean_fip: Extra inputs are not permitted" in (
        done.stderr
    )
    (case / "case.toml").write_text(
        'scene = "scene.toml"\n[sweep]\nparams = { "render.steps" = "8:72:65" }\n'
    )
    done = run_cli("validate", case, runner=runner)
    assert done.returncode == 2, done.describe()
    assert "sweep makes 65 images, over the limit of 64 per case (MAX_CASE_IMAGES)" in done.stderr
    assert load_case(CASES / "user-sphere").images[0].name == "scene"


def test_the_example_workflow_s_validate_step_runs_as_written(runner: Path, tmp_path: Path) -> None:
    """docs/ci/vkvol-validate.yml: its install step is this checkout's `make build`, its cache
    is the folder the runner and the budget history use, and its validate step, run as written
    from a game's checkout beside vkvol's, passes on a tree of shaders and cases."""
    workflow = yaml.safe_load((REPO_ROOT / "docs" / "ci" / "vkvol-validate.yml").read_text())
    steps = workflow["jobs"]["validate"]["steps"]
    assert workflow["jobs"]["validate"]["container"] == "debian:12"
    install = next(s for s in steps if s.get("name", "").startswith("Install vkvol"))
    assert install["run"] == "make -C vkvol build"
    assert re.search(r"^build: setup ", (REPO_ROOT / "Makefile").read_text(), re.M)
    cache = next(s for s in steps if s.get("uses", "").startswith("actions/cache"))
    assert cache["with"]["path"] == "~/.cache/vkvol"
    step = next(s for s in steps if "vkvol validate" in s.get("run", ""))
    game = tmp_path / "game"
    for name in ("sphere-a", "sphere-b"):
        shutil.copytree(CASES / "user-sphere", game / "shaders" / "cases" / name)
    shutil.copy(DATA / "shader_tree" / "pass" / "blur.comp", game / "shaders")
    (tmp_path / "vkvol").symlink_to(REPO_ROOT)
    environment = {**os.environ, "VKVOL_RUNNER": str(runner), "HOME": str(tmp_path / "home")}
    environment.pop("VKVOL_CACHE_DIR", None)
    environment.pop("XDG_CACHE_HOME", None)
    done = subprocess.run(["bash", "-c", step["run"]], cwd=tmp_path / step["working-directory"],
                          env=environment, capture_output=True, text=True, check=False)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.splitlines()[-1].startswith(
        "::notice title=vkvol validate::1 module(s): 1 passed"
    ), done.stdout
    suites = ElementTree.parse(game / "out" / "validate.xml").getroot().findall("testsuite")
    assert [s.get("tests") for s in suites] == ["1", "2"]
    assert (game / "out" / "review" / "index.html").is_file()
    # The history went where the cache step keeps it (the runner's cache folder).
    history = tmp_path / "home" / ".cache" / "vkvol" / "validate" / "spirv-sizes.json"
    assert len(json.loads(history.read_text())) == 2
    assert list((tmp_path / "home" / ".cache" / "vkvol" / "spirv").glob("*.spv"))


def test_a_tree_s_own_interface_holds_every_module(runner: Path, tmp_path: Path) -> None:
    """tests/data/validate/contract_tree declares its host interface in vkvol.toml: push
    constants, a uniform buffer, a combined sampler, a separate texture and sampler, a storage
    image. Every module passes; a binding moved or of another kind is named."""
    tree = tmp_path / "tree"
    shutil.copytree(DATA / "validate" / "contract_tree", tree)
    done, report = validate(tmp_path, tree, "--no-cache", runner=runner)
    assert done.returncode == 0, done.describe()
    kinds = {b["kind"] for f in report["files"] for b in f["reflection"]["bindings"]}
    assert kinds == {
        "uniform buffer", "combined image sampler", "sampled image", "sampler", "storage image",
    }  # fmt: skip
    fragment = tree / "smoke.frag"
    fragment.write_text(fragment.read_text().replace("binding = 3) uniform sampler",
                                                     "binding = 5) uniform sampler"))  # fmt: skip
    done, report = validate(tmp_path, tree, "--no-cache", runner=runner)
    assert done.returncode == 1, done.describe()
    assert "set 0 binding 5 (point_sampler) is not in the interface" in done.stdout
    fragment.write_text(fragment.read_text().replace("binding = 5) uniform sampler",
                                                     "binding = 4) uniform sampler"))  # fmt: skip
    done, _ = validate(tmp_path, tree, "--no-cache", runner=runner)
    assert "set 0 binding 4 (point_sampler) is a sampler, expected a storage image" in done.stdout
    config = tree / "vkvol.toml"
    config.write_text(config.read_text().replace('"sampler" }', '"samplr" }'))
    done = run_cli("validate", tree, runner=runner)
    assert done.returncode == 2, done.describe()
    assert "vkvol.toml: validate.interface" in done.stderr and "bindings.3.kind" in done.stderr
