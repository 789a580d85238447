"""`vkvol validate`: a shader tree compiled and validated as glslangValidator -V and spirv-val
would, file by file, with reports a CI system reads (text, GitHub annotations, JUnit XML,
JSON). `discover` finds the shader files, `config` reads a tree's `vkvol.toml` (files, includes,
defines, permutations), `results` runs `vkvol-runner validate` on the modules, and `reports`
writes what CI reads."""

from .config import CONFIG_NAME, Module, modules, plain_modules
from .discover import MAX_FILES, STAGE_EXTENSIONS, DiscoverError, shader_files
from .reports import github_annotations, json_report, junit_xml, summary, text_report
from .results import FileResult, ValidateError, validate_modules

__all__ = [
    "CONFIG_NAME",
    "Module",
    "modules",
    "plain_modules",
    "MAX_FILES",
    "STAGE_EXTENSIONS",
    "DiscoverError",
    "FileResult",
    "ValidateError",
    "github_annotations",
    "json_report",
    "junit_xml",
    "summary",
    "shader_files",
    "text_report",
    "validate_modules",
]
