"""What a job may keep for download: its images (every task's EXR and PNG are stored, the PNG
also being the page's thumbnail), its report and its flipbook. The API, the workers and the
client read this one list."""

from __future__ import annotations

__all__ = ["OUTPUTS"]

OUTPUTS = ("exr", "png", "report", "flipbook")
