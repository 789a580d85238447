"""`vkvol gallery`: every example scene rendered, its PNG beside a markdown index of them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..paths import repo_root

__all__ = ["INDEX_NAME", "GalleryEntry", "default_scenes", "gallery_markdown", "index_page"]

INDEX_NAME = "index.md"


@dataclass(frozen=True)
class GalleryEntry:
    name: str  # the scene file's stem, and the PNG's
    technique: str
    width: int
    height: int
    gpu_ms: float | None

    @property
    def png(self) -> str:
        return f"{self.name}.png"


def default_scenes(root: Path | None = None) -> list[Path]:
    """Every scene in the checkout's scenes/ folder, by name."""
    return sorted(((repo_root() if root is None else root) / "scenes").glob("*.toml"))


def gallery_markdown(
    entries: Sequence[GalleryEntry],
    device: str | None = None,
    image_prefix: str = "",
    validation: bool = False,
) -> str:
    """The gallery's markdown table (scene, picture, technique, size, GPU time), the pictures
    linked as `image_prefix + NAME.png` (relative, so that the page works where it is copied),
    and a line naming the device the times are from."""
    lines = [
        "| scene | picture | technique | size | gpu_ms |",
        "| --- | --- | --- | --- | --- |",
    ]
    for entry in entries:
        timing = f"{entry.gpu_ms:.1f}" if entry.gpu_ms is not None else "?"
        picture = f"![{entry.name}]({image_prefix}{entry.png})"
        lines.append(
            f"| `{entry.name}` | {picture} | {entry.technique} | {entry.width}x{entry.height} "
            f"| {timing} |"
        )
    text = "\n".join(lines) + "\n"
    if device:
        layers = "on" if validation else "off"
        text += f"\nGPU times of one render each on {device}, validation layers {layers}.\n"
    return text


def index_page(
    entries: Sequence[GalleryEntry], device: str | None, validation: bool = False
) -> str:
    """DIR/index.md: a title, how it was made, and the table."""
    return (
        "# Gallery\n\n"
        "Every example scene at its own size, written by `vkvol gallery --out DIR`: "
        "`scenes/NAME.toml` is `NAME.png` here.\n\n"
        + gallery_markdown(entries, device, validation=validation)
    )
