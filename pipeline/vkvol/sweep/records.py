"""Point records: `points/NAME.json`, one per rendered point, written as each image arrives, so
that an interrupted sweep keeps what it rendered and a rerun finds it."""

from __future__ import annotations

import hashlib
import math
import shutil
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError

from ..files import write_json
from ..job.manifest import ImageEvent, ImageTimes
from ..job.model import Contract
from ..metrics import Errors
from .config import POINTS_DIR
from .plan import Planned

__all__ = [
    "PointErrors",
    "PointRecord",
    "load_records",
    "record_from_event",
    "remove_leftovers",
    "write_record",
]


class PointErrors(Contract):
    """A point's errors against its reference (vkvol.metrics.compare)."""

    reference: str = Field(description="the reference's key")
    rmse: float
    max_abs: float
    psnr_db: float | None = Field(description="null when the image equals its reference")
    rel_mse: float
    flip: float
    nan: int
    inf: int

    @classmethod
    def of(cls, reference: str, errors: Errors) -> PointErrors:
        # JSON has no infinity: an image equal to its reference has PSNR null.
        values = {
            k: None if isinstance(v, float) and not math.isfinite(v) else v
            for k, v in errors.as_dict().items()
        }
        return cls(reference=reference, **values)


class PointRecord(Contract):
    """`points/NAME.json`: a rendered point, its image as the runner reported it, and its
    errors once scored."""

    version: Literal[3] = 3
    key: str = Field(description="the point's content key")
    index: int = Field(ge=0)
    values: dict[str, Any] = Field(description="the swept keys' values of this point")
    series: str = Field(description="the plot series: technique and features")
    image: ImageTimes = Field(description="the point's image as the runner reported it")
    device: str
    driver: str
    # The files as the runner wrote them: a rerun reuses the point only when they still are.
    exr_sha256: str
    png_sha256: str
    errors: PointErrors | None = None

    @property
    def name(self) -> str:
        return self.image.name

    @property
    def exr(self) -> str:
        """The image, relative to the sweep's folder."""
        return f"{POINTS_DIR}/{self.image.exr}"

    @property
    def png(self) -> str:
        return f"{POINTS_DIR}/{self.image.png}"


def load_records(points_dir: Path) -> dict[str, PointRecord]:
    """Complete records by key: a record that reads as one and whose EXR and PNG are there."""
    records: dict[str, PointRecord] = {}
    for path in sorted(points_dir.glob("*.json")) if points_dir.is_dir() else []:
        if path.name.startswith("."):
            continue
        try:
            record = PointRecord.model_validate_json(path.read_bytes())
        except (OSError, ValidationError):
            continue  # an older sweep's, or damaged: the point is rendered again
        out = points_dir.parent
        if _digest(out / record.exr) == record.exr_sha256 and (
            _digest(out / record.png) == record.png_sha256
        ):
            records[record.key] = record
    return records


def _digest(path: Path) -> str | None:
    """The file's sha256, or None when it cannot be read."""
    try:
        with open(path, "rb") as file:
            return hashlib.file_digest(file, "sha256").hexdigest()
    except OSError:
        return None


def write_record(points_dir: Path, record: PointRecord) -> None:
    write_json(points_dir / f"{record.name}.json", record.model_dump(mode="json"))


def record_from_event(
    event: ImageEvent, item: Planned, device: tuple[str, str], points_dir: Path
) -> PointRecord:
    """The record of a point the runner has just rendered into `points_dir` (`device`: its
    name and driver). Raises OSError when its files cannot be read back."""
    digests = {}
    for kind, name in (("exr", event.exr), ("png", event.png)):
        digest = _digest(points_dir / name)
        if digest is None:
            raise OSError(f"{points_dir / name}: the runner reported it, but it cannot be read")
        digests[f"{kind}_sha256"] = digest
    return PointRecord(
        key=item.key,
        index=item.point.index,
        values=item.point.values,
        series=item.series,
        image=ImageTimes.model_validate(event.model_dump(exclude={"event", "images"})),
        device=device[0],
        driver=device[1],
        **digests,
    )


def remove_leftovers(out: Path) -> None:
    """What a killed sweep into `out` left half-way: temporary files of the runner or of a
    record write, and the work folders of converged references (a finished one is removed by
    its own run)."""
    points_dir = out / POINTS_DIR
    if points_dir.is_dir():
        for path in points_dir.glob(".*"):
            if ".tmp" in path.name:
                path.unlink(missing_ok=True)
    for work in out.glob(".references-*"):
        if work.is_dir():
            shutil.rmtree(work, ignore_errors=True)
