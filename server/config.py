"""Server settings, from arguments or ``KDMR_*`` environment variables."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Where to listen, where to keep data, and how links to runs are spelled.

    Each field can be set by the environment: ``KDMR_HOST``, ``KDMR_PORT``,
    ``KDMR_DATA_DIR``, ``KDMR_PUBLIC_URL``.
    """

    model_config = SettingsConfigDict(env_prefix="KDMR_")

    host: str = Field(default="127.0.0.1", description="interface to bind")
    port: int = Field(default=8000, ge=0, le=65535, description="TCP port of the API")
    data_dir: Path = Field(default=Path("data"), description="folder of the run store")
    public_url: str | None = Field(
        default=None, description="base URL of share links; default http://HOST:PORT")
