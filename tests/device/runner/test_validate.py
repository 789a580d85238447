"""`vkvol validate` (and `vkvol-runner validate` under it): on a tree of every stage glslang
compiles for Vulkan (mesh, task and the ray-tracing stages among them), with includes beside the
file and through -I, `#extension`s and broken files, the verdict for every file is the one that
`glslangValidator -V` followed by `spirv-val` gives, at two target environments; a file with
a stage's name but no main() is skipped, not failed; and the reports (text, GitHub
annotations, JUnit XML, JSON) say what CI reads."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest
from support.paths import DATA, REPO_ROOT, SCENES, SHADERS
from support.runner import run_cli
from vkvol.validate import shader_files

TREE = DATA / "shader_tree"
COMMON = TREE / "common"


def reference_verdict(shader: Path, target_env: str, scratch: Path) -> str:
    """What glslangValidator -V and spirv-val say of one file: pass, fail, or no-main."""
    module = scratch / "module.spv"
    compiled = subprocess.run(
        ["glslangValidator", "-V", "--target-env", target_env, f"-I{COMMON}", str(shader),
         "-o", str(module)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if compiled.returncode != 0:
        # Exit 3 is a link failure after a clean compile: a missing main() alone.
        no_main = compiled.returncode == 3 and "Missing entry point" in compiled.stdout
        return "no-main" if no_main else "fail"
    valid = subprocess.run(
        ["spirv-val", "--target-env", target_env, str(module)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    return "pass" if valid.returncode == 0 else "fail"


@pytest.mark.parametrize("target_env", ["vulkan1.2", "vulkan1.0"])
def test_every_verdict_is_glslangvalidators_and_spirv_vals(
    runner: Path, tmp_path: Path, target_env: str
) -> None:
    if shutil.which("glslangValidator") is None or shutil.which("spirv-val") is None:
        pytest.fail("glslang-tools and spirv-tools are installed by scripts/setup.sh")
    report = tmp_path / "verdicts.json"
    done = run_cli(
        "validate", TREE, "-I", COMMON, "--target-env", target_env, "--json", report,
        "--no-cache", runner=runner,
    )  # fmt: skip
    assert done.returncode == 1, done.describe()  # fail/ holds broken files
    verdicts = {Path(f["file"]).name: f for f in json.loads(report.read_text())["files"]}
    files = shader_files([TREE])
    assert sorted(verdicts) == sorted(f.name for f in files)
    stages = {verdict["stage"] for verdict in verdicts.values()}
    assert len(stages) == 14, stages  # every stage, each at least once
    expected = {f.name: reference_verdict(f, target_env, tmp_path) for f in files}
    ours = {name: v["status"] for name, v in verdicts.items()}
    # The one difference, on purpose: a stage file with no main() is meant to be included.
    assert ours == {n: "skip" if e == "no-main" else e for n, e in expected.items()}
    assert expected["helpers.frag"] == "no-main"
    if target_env == "vulkan1.2":
        assert {n for n, e in expected.items() if e == "pass"} == {
            f.name for f in files if f.parent.name == "pass"
        }
    else:  # mesh and ray-tracing stages need SPIR-V 1.4: refused for Vulkan 1.0, by both
        assert ours["camera.rgen"] == ours["meshlet.mesh"] == "fail"
        assert ours["blur.comp"] == "pass"


def test_failures_are_placed_for_ci_and_reported_in_every_format(
    runner: Path, tmp_path: Path
) -> None:
    junit, spirv = tmp_path / "junit.xml", tmp_path / "spirv"
    done = run_cli(
        "validate", TREE / "fail", TREE / "pass" / "blur.comp", "-I", COMMON, "--format",
        "github", "--junit", junit, "--emit-spirv", spirv, runner=runner,
    )  # fmt: skip
    assert done.returncode == 1, done.describe()
    annotations = done.stdout.splitlines()
    syntax = TREE / "fail" / "syntax.frag"
    assert any(
        line.startswith(f"::error file={syntax},line=3,title=fragment shader::")
        for line in annotations
    ), annotations
    # An error inside an included file is placed in that file.
    assert any(f"file={TREE / 'fail' / 'broken.glsl'},line=1," in line for line in annotations)
    assert annotations[-1].startswith("::notice title=vkvol validate::7 module(s): 1 passed")

    suite = ElementTree.parse(junit).getroot().find("testsuite")
    assert suite is not None
    assert (suite.get("tests"), suite.get("failures"), suite.get("skipped")) == ("7", "6", "0")
    cases = {Path(case.get("name", "")).name: case for case in suite.iter("testcase")}
    assert cases["blur.comp"].find("failure") is None
    failure = cases["syntax.frag"].find("failure")
    assert failure is not None and "syntax.frag:3" in (failure.text or "")
    # Only what passed is emitted, as SPIR-V that spirv-val accepts.
    (module,) = list(spirv.rglob("*.spv"))
    assert module.name == "blur.comp.spv" and module.read_bytes()[:4] == b"\x03\x02\x23\x07"
    subprocess.run(["spirv-val", "--target-env", "vulkan1.2", str(module)], check=True)


def test_a_plain_folder_passes_with_text_output_and_a_skip(runner: Path, tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    shutil.copytree(TREE / "pass", tree / "pass")
    shutil.copytree(COMMON, tree / "common")
    cache, report = tmp_path / "cache", tmp_path / "verdicts.json"
    first = run_cli("validate", tree, "-I", tree / "common", "--cache-dir", cache, runner=runner)
    assert first.returncode == 0, first.describe()
    done = run_cli("validate", tree, "-I", tree / "common", "--cache-dir", cache, "--json",
                   report, runner=runner)  # fmt: skip
    assert done.returncode == 0, done.describe()
    assert done.stdout == first.stdout
    verdicts = json.loads(report.read_text())["files"]
    assert all(v["cached"] for v in verdicts if v["status"] == "pass"), (
        "a second run compiles nothing"
    )
    assert f"skip {tree / 'common' / 'helpers.frag'}: no main(), included by others" in done.stdout
    assert done.stdout.rstrip().endswith("15 module(s): 14 passed, 0 failed, 1 skipped "
                                         "(no main(): included by others)")  # fmt: skip


def test_bad_paths_and_options_are_usage_errors(runner: Path, tmp_path: Path) -> None:
    missing = run_cli("validate", tmp_path / "nowhere", runner=runner)
    assert missing.returncode == 2 and "no such file or folder" in missing.stderr
    (tmp_path / "notes.txt").write_text("not a shader")
    unnamed = run_cli("validate", tmp_path / "notes.txt", runner=runner)
    assert unnamed.returncode == 2 and "not named for a shader stage" in unnamed.stderr
    jobs = run_cli("validate", TREE / "pass", "--jobs", "0", runner=runner)
    assert jobs.returncode == 2 and "--jobs 0: must be 1 to 256" in jobs.stderr


def test_the_readmes_example_runs_as_written(runner: Path, tmp_path: Path) -> None:
    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    block, cases_block = re.findall(r"```sh\n(\.venv/bin/vkvol validate .*?)\n```", text, re.S)
    words = shlex.split(block.replace("\\\n", " "))
    assert words[:2] == [".venv/bin/vkvol", "validate"]
    # Its out/ in a scratch folder; run from the checkout, as the README's reader does.
    args = [w.replace("out/", f"{tmp_path}/out/") for w in words[1:]]
    done = run_cli(*args, runner=runner)  # run_cli runs in the checkout
    assert done.returncode == 0, done.describe()
    assert done.stdout.rstrip().endswith("14 passed, 0 failed, 0 skipped (no main(): included by "
                                         "others)")  # fmt: skip
    suite = ElementTree.parse(tmp_path / "out" / "validate.xml").getroot().find("testsuite")
    assert suite is not None and suite.get("tests") == "14"
    assert len(list((tmp_path / "out" / "spirv").rglob("*.spv"))) == 14
    # The test cases' example: one case fails, and the review page shows it.
    words = shlex.split(cases_block.replace("\\\n", " "), comments=True)
    args = [w.replace("out/", f"{tmp_path}/out/") for w in words[1:]]
    done = run_cli(*args, "--history", tmp_path / "history.json", runner=runner)
    assert done.returncode == 1, done.describe()
    assert "3 case(s): 2 passed, 1 failed, 0 timed out, 0 crashed" in done.stdout
    page = (tmp_path / "out" / "review" / "index.html").read_text()
    assert page.count("<section class='case' data-status='fail'>") == 1


def test_the_projects_own_shaders_and_example_scenes_validate(runner: Path, tmp_path: Path) -> None:
    """shaders/ by its vkvol.toml, and every example scene as a case (scenes/cases/): rendered
    at 48x48 with the validation layer, held to its golden and to its SPIR-V budget."""
    report = tmp_path / "own.json"
    done = run_cli("validate", SHADERS, SCENES / "cases", "--no-cache", "--json", report,
                   "--history", tmp_path / "history.json", runner=runner)  # fmt: skip
    assert done.returncode == 0, done.describe()
    document = json.loads(report.read_text())
    verdicts = document["files"]
    # 5 technique stages x 5 volume kinds, the light pass x 5 kinds x the octave limit on and
    # off, march x 5 analytic shapes, 3 probes.
    assert len(verdicts) == 43 and all(v["status"] == "pass" for v in verdicts)
    kinds = {v["defines"].get("VKVOL_VOLUME_KIND") for v in verdicts if "march" in v["file"]}
    assert len(kinds) == 6, kinds
    # Each permutation is its own module (the names resolve through vkvol_interface.h).
    sizes = {v["spirv_bytes"] for v in verdicts if v["file"].endswith("march.comp.glsl")}
    assert len(sizes) >= 8, sizes
    assert all(0 < v["instructions"] < v["spirv_bytes"] / 4 for v in verdicts)
    examples = sorted(p.stem for p in [*SCENES.glob("*.toml"), *SCENES.glob("analytic/*.toml")])
    cases = {Path(c["case"]).name: c for c in document["cases"]}
    assert sorted(cases) == examples
    assert all(c["status"] == "pass" and c["pipelines"] for c in cases.values())
    assert {c["images"][0]["mean_flip"] for c in cases.values()} == {0.0}


def test_a_vkvol_toml_makes_one_module_per_permutation_and_names_the_failing_one(
    runner: Path, tmp_path: Path
) -> None:
    tree = tmp_path / "tree"
    (tree / "inc").mkdir(parents=True)
    (tree / "inc" / "quality.glsl").write_text("const int kQuality = QUALITY;\n")
    (tree / "blur.comp").write_text(
        "#version 450\n#extension GL_GOOGLE_include_directive : require\n"
        '#include "quality.glsl"\nlayout(local_size_x = 1) in;\n'
        "#if QUALITY > 2\n#error QUALITY above 2 is not supported\n#endif\n"
        "void main() {}\n"
    )
    (tree / "vkvol.toml").write_text(
        '[validate]\ninclude = ["inc"]\n\n[[validate.permutations]]\nfiles = ["*.comp"]\n'
        "matrix = { QUALITY = [1, 2, 3] }\n"
    )
    junit = tmp_path / "junit.xml"
    done = run_cli("validate", tree, "--no-cache", "--junit", junit, runner=runner)
    assert done.returncode == 1, done.describe()
    assert f"FAIL {tree / 'blur.comp'} [QUALITY=3] (compute)" in done.stdout
    assert "QUALITY above 2 is not supported" in done.stdout
    assert done.stdout.rstrip().endswith("3 module(s): 2 passed, 1 failed, 0 skipped (no main(): "
                                         "included by others)")  # fmt: skip
    suite = ElementTree.parse(junit).getroot().find("testsuite")
    assert suite is not None
    names = sorted(case.get("name", "") for case in suite.iter("testcase"))
    assert names == [f"{tree / 'blur.comp'} [QUALITY={q}]" for q in (1, 2, 3)]


def test_a_wrong_vkvol_toml_is_named_before_anything_compiles(runner: Path, tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    tree.mkdir()
    shutil.copy(TREE / "pass" / "blur.comp", tree)
    (tree / "vkvol.toml").write_text('[validate]\nincludes = ["inc"]\n')
    misspelt = run_cli("validate", tree, runner=runner)
    assert misspelt.returncode == 2
    assert f"{tree / 'vkvol.toml'}: validate.includes: Extra inputs are not permitted" in (
        misspelt.stderr
    ), misspelt.stderr
    (tree / "vkvol.toml").write_text(
        '[[validate.permutations]]\nfiles = ["*.comp"]\n'
        "matrix = { A = ["
        + ", ".join(map(str, range(100)))
        + "], B = ["
        + ", ".join(map(str, range(100)))
        + "] }\n"
    )
    huge = run_cli("validate", tree, runner=runner)
    assert huge.returncode == 2
    assert "makes 10000 modules of each file, over the limit of 4096 (MAX_PERMUTATIONS)" in (
        huge.stderr
    ), huge.stderr


def test_the_interface_check_names_the_binding_at_fault(runner: Path, tmp_path: Path) -> None:
    """A tree written against vkvol_interface.h says so in its vkvol.toml (as shaders/ does);
    a module whose bindings differ fails, naming the binding, what it is and what is expected."""
    tree = tmp_path / "tree"
    tree.mkdir()
    shutil.copy(TREE / "pass" / "blur.comp", tree)
    (tree / "vkvol.toml").write_text("[validate]\ninterface = true\n")
    done = run_cli("validate", tree, "--no-cache", runner=runner)
    assert done.returncode == 1, done.describe()
    assert "binding 0 (Data) is a storage buffer, expected a storage image" in done.stdout
    (tree / "vkvol.toml").write_text("[validate]\n")
    assert run_cli("validate", tree, "--no-cache", runner=runner).returncode == 0
