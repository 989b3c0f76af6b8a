"""Where ``kdmr run`` and ``kdmr runs`` keep runs: the local store, or a running server.

Both answer in the REST API's own models, so a command prints and writes the same thing
whichever it uses. The local store runs the same :class:`~server.service.TunerService` the
server runs; a server is reached with :class:`kdmr_client.Client`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from kdmr_core.scenario import ScenarioIn
from server.cli.common import settings_from_args, use_numba_cache
from server.cli.exits import BAD_INPUT, UNAVAILABLE, CliError
from server.schemas import RunPage, RunResponse, RunSummary

#: What ``-o`` writes, by suffix.
EXPORTS = {".json": "the REST body (JSON)", ".npz": "the REST body, series as numpy arrays",
           ".csv": "the series (CSV)", ".yaml": "the scenario (YAML for kdmr run)",
           ".yml": "the scenario (YAML for kdmr run)",
           ".html": "the offline copy (3D playback, charts, metrics; no server needed)"}


def export_suffix(path: Path, field: str = "-o") -> str:
    """The suffix of an ``-o`` file, if it is one of :data:`EXPORTS`.

    Raises:
        CliError: another suffix (the formats are listed).
    """
    suffix = path.suffix.lower()
    if suffix not in EXPORTS:
        kinds = "; ".join(f"{s} {what}" for s, what in EXPORTS.items())
        raise CliError(f"{field} {path}: unknown suffix {suffix or '(none)'!r}; one of: {kinds}",
                       BAD_INPUT)
    return suffix


@dataclass(frozen=True)
class Listing:
    """Which runs a listing shows and in which order (the REST listing's query)."""

    tags: tuple[str, ...] = ()
    preset: str | None = None
    q: str | None = None
    sort: str = "-created_at"


class Runs(Protocol):
    """Runs somewhere: stored, read, listed, exported."""

    def run(self, request: ScenarioIn) -> RunResponse:
        """Run and store ``request``; its full-rate body."""
        ...

    def get(self, run_id: str) -> RunResponse:
        """A stored run's full-rate body."""
        ...

    def page(self, limit: int, before: str | None, listing: Listing) -> RunPage:
        """One page of the listing, filtered and sorted."""
        ...

    def export(self, run_id: str, suffix: str) -> bytes:
        """A stored run as the file :data:`EXPORTS` names for ``suffix``."""
        ...

    def edit(self, run_id: str, changes: dict[str, Any]) -> RunSummary:
        """Change a run's name, notes or tags (a PATCH body)."""
        ...

    def delete(self, run_id: str) -> None:
        """Delete a run."""
        ...

    def link(self, body: RunResponse) -> str | None:
        """The link to print for a run (None: where the store is served is unknown)."""
        ...

    def close(self) -> None:
        """Let go of the store or the connection."""
        ...


class LocalRuns:
    """The run store under ``--data-dir``, through the server's own service."""

    def __init__(self, args: argparse.Namespace) -> None:
        settings = settings_from_args(args)
        use_numba_cache(settings.data_dir)
        from server.main import offline_playback
        from server.service import TunerService
        from server.store import FILENAME, RunStore, StoreError

        try:
            settings.data_dir.mkdir(parents=True, exist_ok=True)
            self.store = RunStore(settings.data_dir / FILENAME)
        except (StoreError, OSError) as exc:
            raise CliError(str(exc), UNAVAILABLE) from exc
        self.public_url = settings.public_url
        self.service = TunerService(self.store, settings.public_url,
                                    playback=offline_playback, fallback_url=settings.base_url)

    def run(self, request: ScenarioIn) -> RunResponse:
        """Run and store ``request`` (or read it, if stored)."""
        return self.service.stored_body(self.service.create_run(request))

    def get(self, run_id: str) -> RunResponse:
        """A stored run."""
        return self.service.get_body(run_id)

    def page(self, limit: int, before: str | None, listing: Listing) -> RunPage:
        """One page of the listing."""
        return self.service.recent_runs(limit, before, None, tags=listing.tags,
                                        preset=listing.preset, q=listing.q, sort=listing.sort)

    def export(self, run_id: str, suffix: str) -> bytes:
        """A stored run as a file."""
        from server.api.encoding import encode
        from server.api.npz import run_npz

        service = self.service
        if suffix == ".json":
            return encode(service.get_body(run_id))
        if suffix == ".npz":
            return run_npz(service.get_body(run_id))
        if suffix == ".csv":
            return "".join(service.series_csv(run_id)).encode()
        if suffix == ".html":
            return service.offline_copy(run_id).encode()
        return service.scenario_yaml(run_id).encode()

    def edit(self, run_id: str, changes: dict[str, Any]) -> RunSummary:
        """Change a run's metadata."""
        from server.scenario_files import validate_mapping
        from server.schemas import RunPatch

        return self.service.update_run_meta(run_id, validate_mapping(changes, RunPatch))

    def delete(self, run_id: str) -> None:
        """Delete a run."""
        self.service.delete_run(run_id)

    def link(self, body: RunResponse) -> str | None:
        """The share link, when ``--public-url`` says where this store is served."""
        return body.share_url if self.public_url else None

    def close(self) -> None:
        """Close the store."""
        self.store.close()


class RemoteRuns:
    """A running server (``--server URL``), with its token if it wants one."""

    def __init__(self, url: str, token: str | None) -> None:
        from kdmr_client import Client

        self.url = url.rstrip("/")
        self.client = Client(self.url, token=token)

    def run(self, request: ScenarioIn) -> RunResponse:
        """Post ``request``."""
        return self._call(self.client.run, request.model_dump(mode="json", exclude_unset=True))

    def get(self, run_id: str) -> RunResponse:
        """A stored run."""
        return self._call(self.client.get, run_id)

    def page(self, limit: int, before: str | None, listing: Listing) -> RunPage:
        """One page of the listing."""
        return self._call(self.client.page, limit, before, tag=list(listing.tags) or None,
                          preset=listing.preset, q=listing.q, sort=listing.sort)

    def export(self, run_id: str, suffix: str) -> bytes:
        """A stored run as the server exports it."""
        if suffix == ".npz":
            return self._call(self.client.download, run_id, format="npz")
        name = {".json": "", ".csv": "series.csv", ".html": "offline.html"}.get(
            suffix, "scenario.yaml")
        return self._call(self.client.download, run_id, name)

    def edit(self, run_id: str, changes: dict[str, Any]) -> RunSummary:
        """PATCH the run."""
        return self._call(self.client.edit, run_id, **changes)

    def delete(self, run_id: str) -> None:
        """DELETE the run."""
        self._call(self.client.delete, run_id)

    def link(self, body: RunResponse) -> str | None:
        """The share link the server gave (built from the address used to reach it)."""
        return body.share_url

    def close(self) -> None:
        """Close the connection."""
        self.client.close()

    def _call(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        import httpx

        from kdmr_client import ApiError

        try:
            return fn(*args, **kwargs)
        except ApiError as exc:
            code = BAD_INPUT if exc.status == 422 else UNAVAILABLE
            raise CliError(f"{self.url}: {exc.problem.detail}", code) from exc
        except httpx.HTTPError as exc:
            raise CliError(f"cannot reach {self.url}: {exc}", UNAVAILABLE) from exc


def open_runs(args: argparse.Namespace) -> Runs:
    """The server of ``--server``, else the local store."""
    if getattr(args, "server", None):
        return RemoteRuns(args.server, getattr(args, "token", None))
    return LocalRuns(args)
