"""Server settings, from arguments or ``KDMR_*`` environment variables."""

from __future__ import annotations

import json
from functools import cache
from importlib.metadata import version
from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from server.auth import read_tokens
from server.forwarded import TrustedProxies, clean_root_path


class Settings(BaseSettings):
    """Where to listen, where to keep data, and how links to runs are spelled.

    Each field can be set by the environment: ``KDMR_HOST``, ``KDMR_PORT``,
    ``KDMR_DATA_DIR``, ``KDMR_PUBLIC_URL``, ``KDMR_CORS_ORIGINS`` (a JSON list),
    ``KDMR_MAX_BODY_BYTES``, ``KDMR_MAX_RUNNING``, ``KDMR_MAX_QUEUED``, ``KDMR_SCHEDULER``,
    ``KDMR_WORKERS``, ``KDMR_STUDY_MEMBERS_MAX``, ``KDMR_FORWARDED_ALLOW_IPS``,
    ``KDMR_ROOT_PATH``, ``KDMR_AUTH_TOKEN``, ``KDMR_AUTH_TOKEN_FILE``, ``KDMR_SHARE_KEYS``.
    """

    model_config = SettingsConfigDict(env_prefix="KDMR_")

    host: str = Field(default="127.0.0.1", description="interface to bind")
    port: int = Field(default=8000, ge=0, le=65535, description="TCP port of the API")
    data_dir: Path = Field(default=Path("data"), description="folder of the run store")
    public_url: str | None = Field(
        default=None, description="base URL of share links; default: the address each reader "
                                  "used (the request's, through trusted proxies)",
        examples=["https://kdmr.example.org"])
    forwarded_allow_ips: list[str] = Field(
        default_factory=lambda: ["127.0.0.1"],
        description="proxies (addresses, CIDR networks or *) whose X-Forwarded-Proto, -Host, "
                    "-For and -Prefix headers are honoured; from anyone else they are ignored")
    root_path: str = Field(default="", description="URL path the app is served under behind a "
                                                   "proxy, e.g. /kdmr", examples=["/kdmr"])
    cors_origins: list[str] = Field(
        default_factory=list, description="origins whose pages may call the API from a "
                                          "browser (CORS); none by default",
        examples=[["https://tools.example.org"]])
    max_body_bytes: int = Field(default=1 << 20, ge=1024, le=1 << 30,
                                description="largest request body accepted [bytes]; "
                                            "larger ones are refused with 413")
    max_running: int | None = Field(default=None, ge=1, le=256,
                                    description="simulations run at once; default one a core")
    max_queued: int = Field(default=16, ge=0, le=1024,
                            description="requests that may wait for a simulation slot; "
                                        "more are refused with 503 and Retry-After")

    scheduler: str | None = Field(
        default=None, description="Dask scheduler studies run on, e.g. tcp://host:8786; "
                                  "default an embedded LocalCluster",
        examples=["tcp://10.0.0.5:8786"])
    workers: int | None = Field(default=None, ge=1, le=256,
                                description="LocalCluster worker processes; default one a "
                                            "core")
    study_members_max: int = Field(default=100_000, ge=1, le=10_000_000,
                                   description="most members one study may have")
    auth_token: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="access tokens: with any, every route and the "
                                          "dashboard want one (Authorization: Bearer, or the "
                                          "login cookie); KDMR_AUTH_TOKEN is a JSON list or "
                                          "one token", repr=False)
    auth_token_file: Path | None = Field(default=None, description="a file of tokens, one a "
                                                                   "line (# comments)")
    share_keys: bool = Field(default=False, description="read-only share links "
                                                        "(/r/{id}?key=...) that open one run "
                                                        "without a token")

    @field_validator("auth_token", mode="before")
    @classmethod
    def _one_token(cls, value: object) -> object:
        if isinstance(value, str):  # KDMR_AUTH_TOKEN: one token, or a JSON list of them
            return json.loads(value) if value.lstrip().startswith("[") else [value]
        return value

    @property
    def tokens(self) -> list[str]:
        """Every configured token (:func:`server.auth.read_tokens`).

        Raises:
            ValueError: a token too short, or an unreadable token file.
        """
        return read_tokens(self.auth_token, self.auth_token_file)

    @property
    def loopback(self) -> bool:
        """True when the server binds a loopback address only."""
        return self.host in ("127.0.0.1", "localhost", "::1") or self.host.startswith("127.")

    @field_validator("cors_origins")
    @classmethod
    def _origins(cls, value: list[str]) -> list[str]:
        for origin in value:
            if origin != "*" and not origin.startswith(("http://", "https://")):
                raise ValueError(f"{origin!r}: an origin is http(s)://host[:port] or *")
        return [origin.rstrip("/") for origin in value]

    @field_validator("forwarded_allow_ips")
    @classmethod
    def _proxies(cls, value: list[str]) -> list[str]:
        TrustedProxies(value)  # raises ValueError naming a bad entry
        return value

    @field_validator("root_path")
    @classmethod
    def _root(cls, value: str) -> str:
        return clean_root_path(value)

    @field_validator("public_url")
    @classmethod
    def _http_url(cls, value: str | None) -> str | None:
        if value is not None and not value.startswith(("http://", "https://")):
            raise ValueError("must be an absolute http:// or https:// URL")
        return value.rstrip("/") if value is not None else None

    @property
    def base_url(self) -> str:
        """Base of links made outside a request: ``public_url``, else the bound address."""
        if self.public_url is not None:
            return self.public_url
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}{self.root_path}"


@cache
def package_version() -> str:
    """KDMR Tuner's version, from the installed package's metadata."""
    return version("kdmr-tuner")
