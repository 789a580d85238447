"""Python packages a command can do without: what is missing, and how to say so.

A full install (`make`, `pipeline/requirements.txt`) has every package. The relocatable bundle
(`scripts/bundle.py`, docs/bundle.md) carries only what rendering and scoring need, so the
sweep report's pictures are left out there with the reason, and a command that needs a missing
package (numba for an fp64 noise reference, tifffile for a TIFF ramp, FastAPI for the service)
stops with one line naming the package instead of a traceback.
"""

from __future__ import annotations

import importlib.util

__all__ = ["PICTURE_MODULES", "distribution", "missing", "missing_message"]

# The Python modules each report picture is drawn with (vkvol.report). The flipbook's PNG is
# drawn with Pillow; without it the flipbook is its EXR atlas and index.
PICTURE_MODULES: dict[str, tuple[str, ...]] = {
    "pareto_png": ("matplotlib",),
    "contact_png": ("PIL", "OpenImageIO"),
}

# Import names that differ from the name pip installs them by.
_DISTRIBUTIONS = {"PIL": "pillow", "yaml": "PyYAML", "jsonschema_rs": "jsonschema-rs"}


def distribution(module: str) -> str:
    """The name pip installs the top-level `module` by."""
    top = module.split(".", 1)[0]
    return _DISTRIBUTIONS.get(top, top)


def missing(*modules: str) -> list[str]:
    """Those of the top-level `modules` that cannot be imported here (found without importing)."""
    return [m for m in modules if importlib.util.find_spec(m) is None]


def missing_message(module: str, needed_for: str) -> str:
    """'<needed_for> needs the Python package P (imported as M), which is not installed here',
    with how to get it."""
    top = module.split(".", 1)[0]
    package = distribution(top)
    named = package if package == top else f"{package} (imported as {top})"
    return (
        f"{needed_for} needs the Python package {named}, which is not installed here: "
        f"install it (pipeline/requirements.txt pins its version), or use a full install "
        f"rather than the bundle"
    )
