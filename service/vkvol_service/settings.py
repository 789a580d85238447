"""The service's configuration, from the environment (`VKVOL_SERVICE_*`) and `vkvol serve`'s
flags (pydantic-settings)."""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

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
