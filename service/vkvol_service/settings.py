"""The service's configuration, from the environment (`VKVOL_SERVICE_*`) and `vkvol serve`'s
flags (pydantic-settings)."""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from .tasks import Limits

__all__ = ["MAX_REQUEST_BYTES", "ServiceSettings", "is_loopback"]

# The largest request body the API reads (a scene's TOML, its overrides and sweep).
MAX_REQUEST_BYTES = 1 << 20


class ServiceSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="VKVOL_SERVICE_", extra="forbid")

    data_dir: Path = Field(default=Path("service-data"), description="database and artifacts")
    database_url: str | None = Field(default=None, description="default: SQLite in data_dir")
    # With a broker the tasks go through Redis to `vkvol worker` processes (the embedded pool
    # does not run); the database is then one they all reach (PostgreSQL).
    broker_url: str | None = Field(default=None, description="redis://HOST:PORT/DB")
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    token: str | None = Field(default=None, min_length=16, description="the bearer token")
    workers: int = Field(default=1, ge=0, le=64, description="embedded worker threads")
    lease_s: float = Field(default=30.0, gt=0)
    timeout_s: float = Field(default=600.0, gt=0, description="one render's --timeout")
    # Scene files a submission may name by path must lie below one of these folders.
    scene_roots: list[Path] = Field(default_factory=list)
    # What one job may ask for (each refused with a 422 that names its setting).
    max_tasks: int = Field(default=1000, ge=1, le=100_000, description="renders in one job")
    max_pixels: int = Field(default=4096 * 4096, ge=1, description="of one image")
    max_steps: int = Field(default=4096, ge=1, description="ray-march or shadow steps")
    max_source_bytes: int = Field(default=64 * 1024, ge=1, description="of one GLSL file")
    # The runner's memory limit (MiB, its data segment: RLIMIT_DATA): lavapipe needs about
    # 210 MiB to start and a 4096 x 4096 image about 1.5 GiB (measured). Then how long finished
    # jobs and their artifacts are kept (by age, or the artifact store's size); none when unset.
    runner_memory_mb: int | None = Field(default=4096, ge=512)
    retention_days: float | None = Field(default=None, gt=0)
    retention_gb: float | None = Field(default=None, gt=0)
    # A file younger than this is never removed (a worker may be about to record it).
    retention_grace_s: float = Field(default=3600.0, ge=0)
    retention_every_s: float = Field(default=600.0, gt=0)

    @property
    def limits(self) -> Limits:
        return Limits(max_tasks=self.max_tasks, max_pixels=self.max_pixels,
                      max_steps=self.max_steps,
                      max_source_bytes=self.max_source_bytes)  # fmt: skip

    @property
    def memory_limit(self) -> int | None:
        return None if self.runner_memory_mb is None else self.runner_memory_mb << 20

    @property
    def url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'service.db').absolute()}"


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
