"""The run record panel: the shown run's name, notes and tags, and the team's recent runs.

A stored run (a shared link, or one saved here) shows its name, notes and tags; editing them
and pressing **Save** stores the run on screen if it is not yet and changes only its
metadata (the same service method as ``PATCH /api/v1/runs/{id}``). **Recent runs** lists the
newest stored runs (name, time, key metrics); each opens in this dashboard.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from html import escape
from typing import Any

import viser

from kdmr_core.metric_catalog import metric
from web.protocol import RunService

#: Runs the recent list shows.
RECENT = 8


class RecordPanel:
    """The record of the run on screen and the recent runs, on ``gui``.

    Args:
        gui: the client's GUI (the folders are added where the caller is).
        service: the shared service.
        store_shown: stores the run on screen (if new) and returns its id; None if none.
        link_base: the address this client's page was opened at (the base of links).
    """

    def __init__(self, gui: viser.GuiApi, service: RunService,
                 store_shown: Callable[[], str | None], link_base: str | None) -> None:
        self.service = service
        self.store_shown = store_shown
        self.link_base = link_base
        self.rid: str | None = None
        with gui.add_folder("Run record"):
            self.name = gui.add_text("name", "", hint="a short name teammates will see")
            self.notes = gui.add_text("notes", "", multiline=True,
                                      hint="what this run is for, what was changed")
            self.tags = gui.add_text("tags", "", hint="comma-separated, e.g. lab, payload-8kg")
            self.save = gui.add_button("Save record", hint="stores the run on screen and its "
                                                          "name, notes and tags")
            self.note = gui.add_markdown("")
        self.recent: viser.GuiHtmlHandle | None = None
        self.save.on_click(lambda _: self.save_record())

    def add_recent(self, gui: viser.GuiApi) -> None:
        """The recent runs folder, where the caller is (below the tuning, say)."""
        with gui.add_folder("Recent runs", expand_by_default=False):
            self.recent = gui.add_html("")
        self.refresh_recent()

    def show(self, rid: str) -> str | None:
        """Fill the fields from run ``rid``'s record (empty for a run not stored yet).

        Returns:
            The run's name, if it has one (the status line shows it).
        """
        self.rid = rid
        record = self.service.record(rid, self.link_base)
        self.name.value = (record.name or "") if record else ""
        self.notes.value = (record.notes or "") if record else ""
        self.tags.value = ", ".join(record.tags) if record else ""
        self.note.content = "" if record else "_not stored yet: Save stores it_"
        return record.name if record else None

    def save_record(self) -> None:
        """Store the run on screen and its name, notes and tags; say what went wrong."""
        rid = self.store_shown()
        if rid is None:
            return
        changes: dict[str, Any] = {
            "name": self.name.value.strip() or None, "notes": self.notes.value.strip() or None,
            "tags": [t.strip() for t in self.tags.value.split(",") if t.strip()]}
        try:
            saved = self.service.set_record(rid, changes, self.link_base)
        except ValueError as exc:  # a field the PATCH rules refuse, named
            self.note.content = f"**⚠ {escape(str(exc))}**"
            return
        self.note.content = f"saved · run `{saved.id}`"
        self.refresh_recent()

    def refresh_recent(self) -> None:
        """Redraw the recent runs list from the store."""
        if self.recent is None:
            return
        try:
            page = self.service.recent_runs(RECENT, None, self.link_base)
        except Exception as exc:  # noqa: BLE001 - a store problem must not break the session
            self.recent.content = f"<p>recent runs unavailable: {escape(str(exc))}</p>"
            return
        self.recent.content = recent_html(page.items)


def markdown_text(text: str) -> str:
    """``text`` shown as itself in markdown (its markup characters escaped)."""
    return re.sub(r"([\\`*_{}\[\]()<>#+!|~-])", r"\\\1", text)


def recent_html(items: list[Any]) -> str:
    """The recent runs as a small table: name (else preset), time, key metrics, a link each."""
    if not items:
        return "<p style='color:#777'>no stored runs yet</p>"
    rows = []
    for item in items:
        title = item.name or item.preset or item.id
        keys = []
        for group, values in item.metrics.items():
            for key, value in list(values.items())[:2]:
                m = metric(f"{group}.{key}")
                keys.append(f"{escape(group)} {escape(m.label or m.key)} {escape(m.text(value))}")
        tags = "".join(f" <code>{escape(t)}</code>" for t in item.tags)
        rows.append(
            f"<tr><td><a href='{escape(item.share_url)}' target='_top'>{escape(title)}</a>"
            f"{tags}<br><small>{item.created_at:%Y-%m-%d %H:%M} · "
            f"{' · '.join(keys)}</small></td></tr>")
    return ("<table style='font-size:0.8rem;width:100%'>" + "".join(rows) + "</table>")
