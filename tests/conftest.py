"""Shared fixtures: one BLAS thread (tiny matrices), the default plant, the app in-process
(``api``) and a live ``kdmr serve`` (``live_server``, ``live_api``) for the tests of the
server itself (exposure, faults, load, the dashboard's websocket, browsers)."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient
from threadpoolctl import threadpool_limits

from kdmr_core.defaults import default_plant
from kdmr_core.plant import Plant
from server.config import Settings
from server.main import create_app

threadpool_limits(limits=1)


@pytest.fixture(scope="session")
def plant() -> Plant:
    """The default plant (arm-derived m_p, l; calibrated m_c)."""
    return default_plant()


def free_port() -> int:
    """A TCP port nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LiveServer:
    """A real ``kdmr serve`` subprocess.

    Args:
        data_dir: its ``--data-dir``.
        extra: more ``kdmr serve`` options.
        prefix: a command the server runs under, e.g. ``unshare`` with a mount step that
            execs the rest (``"$@"``); the process is still ``kdmr`` itself.
        env: variables to add to the environment.
        stderr: a file its standard error goes to (default: the test's).
    """

    def __init__(self, data_dir: Path, *extra: str, prefix: Sequence[str] = (),
                 env: Mapping[str, str] | None = None, stderr: Path | None = None) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.data_dir = data_dir
        exe = Path(sys.executable).with_name("kdmr")
        with contextlib.ExitStack() as files:
            err = files.enter_context(stderr.open("wb")) if stderr is not None else None
            self.proc = subprocess.Popen(
                [*prefix, str(exe), "serve", "--port", str(self.port), "--data-dir",
                 str(data_dir), "--log-level", "warning", *extra],
                env={**os.environ, "OPENBLAS_NUM_THREADS": "1", **(env or {})}, stderr=err)
        self.wait_ready()

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        """Poll /healthz until it answers."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"kdmr serve exited with {self.proc.returncode}")
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1.0).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise TimeoutError("kdmr serve did not answer /healthz")

    def kill(self) -> None:
        """SIGKILL the process (no shutdown code runs) and wait for it."""
        self.proc.kill()
        self.proc.wait()

    def stop(self) -> None:
        """Terminate the process and wait for it."""
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture(scope="session")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """One ``kdmr serve`` for the whole session."""
    server = LiveServer(tmp_path_factory.mktemp("data"))
    yield server
    server.stop()


@pytest.fixture(scope="session")
def app_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """The whole app (API, store, dashboard) in this process, for the whole session."""
    settings = Settings(data_dir=tmp_path_factory.mktemp("app-data"))
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.fixture()
def api(app_client: TestClient) -> httpx.Client:
    """An HTTP client of the app, in-process (FastAPI's test client: real routes, no socket)."""
    return app_client


@pytest.fixture()
def live_api(live_server: LiveServer) -> Iterator[httpx.Client]:
    """An HTTP client of the live server."""
    with httpx.Client(base_url=live_server.url, timeout=60.0) as client:
        yield client
