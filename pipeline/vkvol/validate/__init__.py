"""`vkvol validate`: a shader tree compiled and validated as glslangValidator -V and spirv-val
would, file by file, with reports a CI system reads (text, GitHub annotations, JUnit XML,
JSON). `discover` finds the shader files, `results` runs `vkvol-runner validate` on them, and
`reports` writes what CI reads."""

from .discover import MAX_FILES, STAGE_EXTENSIONS, DiscoverError, shader_files
from .reports import github_annotations, json_report, junit_xml, summary, text_report
from .results import FileResult, ValidateError, validate_files

__all__ = [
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
    "validate_files",
]
