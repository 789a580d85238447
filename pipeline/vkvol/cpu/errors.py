"""The fp64 code's error, apart so that the modules that raise it need not import each other."""

from __future__ import annotations


class NoClosedFormError(ValueError):
    """The scene has no closed form (or no fp64 reference) here; the message says why."""
