"""Runs as team records: the service's side of names, notes, tags, deletion and the listing.

A mixin of :class:`server.service.TunerService` (it needs the service's ``runs`` store and
``share_url``), kept apart so each stays one concept. The dashboard's record panel and the
REST routes call these same methods.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from datetime import datetime
from typing import Any

from server.bodies import summary_body
from server.scenario_files import validate_mapping
from server.schemas import RunPage, RunPatch, RunSummary, iso_utc
from server.store import SORT_DEFAULT, RunFilter, RunNotFoundError, RunStore


class RunRecords:
    """Metadata, deletion and the listing of stored runs (mixed into the service)."""

    @property
    def runs(self) -> RunStore:
        """The run store (the service's)."""
        raise NotImplementedError

    def share_url(self, rid: str, base: str | None = None) -> str:
        """Absolute link to run ``rid``'s page (the service's :meth:`share_url`)."""
        raise NotImplementedError

    def run_revision(self, rid: str) -> str:
        """What of run ``rid`` can change, as text: its metadata (part of its JSON's ETag).

        Raises:
            RunNotFoundError: no run has this id.
            RunGoneError: it was deleted.
        """
        meta = self.runs.meta(rid)
        return json.dumps([meta.name, meta.notes, list(meta.tags),
                           None if meta.updated_at is None else iso_utc(meta.updated_at)])

    def update_run_meta(self, rid: str, patch: RunPatch, base: str | None = None) -> RunSummary:
        """Change the name, notes or tags of run ``rid``: only the fields ``patch`` holds.

        The content, and so the id, never changes. ``base`` is the reader's address, for
        the summary's share link.

        Returns:
            The run as the listing shows it, with its metadata as stored now.

        Raises:
            RunNotFoundError: no run has this id.
            RunGoneError: it was deleted.
            StoreError: the store is read-only or failed (nothing changed).
        """
        summary = self.runs.update_meta(rid, **patch.changes())
        return summary_body(summary, self.share_url(rid, base))

    def delete_run(self, rid: str) -> datetime:
        """Delete run ``rid``; its id answers gone (410) from now on, until stored again.

        Returns:
            When it was deleted (UTC).

        Raises:
            RunNotFoundError: no run has this id.
            RunGoneError: it was deleted already.
            StoreError: the store is read-only or failed (nothing changed).
        """
        return self.runs.delete(rid)

    def recent_runs(self, limit: int, before: str | None = None, base: str | None = None, *,
                    tags: Sequence[str] = (), preset: str | None = None, q: str | None = None,
                    sort: str = SORT_DEFAULT) -> RunPage:
        """A page of the run listing: newest first unless ``sort`` says otherwise.

        Args:
            limit: most runs on the page.
            before: the previous page's ``next_before`` (same filters and sort); None: the
                first page.
            base: the reader's address, for the share links.
            tags: only runs carrying every one of these tags.
            preset: only runs whose scenario started from this preset.
            q: only runs whose name or notes contain this text (case-insensitive).
            sort: ``created_at``, ``-created_at`` (default) or a scalar metric's dotted name,
                ``-`` in front for descending; runs without the metric last, ties newest
                first.

        Raises:
            ParameterError: ``sort`` is not one of those (field ``sort``).
            RunNotFoundError: ``before`` is not in this listing.
        """
        listing = RunFilter(tuple(tags), preset, q, sort)
        runs = self.runs.recent(limit + 1, before, listing)
        items = [summary_body(r, self.share_url(r.id, base)) for r in runs[:limit]]
        return RunPage(items=items, next_before=items[-1].id if len(runs) > limit else None)

    def record(self, rid: str, base: str | None = None) -> RunSummary | None:
        """Run ``rid`` as the listing shows it (name, notes, tags); None unless it is stored."""
        try:
            return summary_body(self.runs.summary(rid), self.share_url(rid, base))
        except RunNotFoundError:  # deleted ones too
            return None

    def set_record(self, rid: str, changes: dict[str, Any],
                   base: str | None = None) -> RunSummary:
        """:meth:`update_run_meta` from a plain mapping (the dashboard's record panel).

        Raises:
            ParameterError: a field breaks the PATCH body's rules (named).
        """
        return self.update_run_meta(rid, validate_mapping(changes, RunPatch), base)
