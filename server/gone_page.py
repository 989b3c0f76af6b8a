"""The page a deleted run's share link opens: 410 Gone, saying when, linking home.

``/r/{id}``, ``/r/{id}/summary`` and ``/r/{id}/offline.html`` answer it once the run is
deleted, so a teammate who follows an old link learns what happened instead of meeting an
error body. It needs no script and no other file; everything in it is escaped.
"""

from __future__ import annotations

from datetime import UTC, datetime
from html import escape

from server.share_page import STYLE


def render_gone_page(run_id: str, deleted_at: datetime, home: str) -> str:
    """The page of deleted run ``run_id``: when it was deleted, and a link to ``home``/.

    Args:
        run_id: the deleted run's id.
        deleted_at: when it was deleted.
        home: the reader's base address (a proxy's prefix included), the dashboard's home.
    """
    rid = escape(run_id)
    moment = deleted_at.astimezone(UTC)
    when = escape(moment.strftime("%Y-%m-%d %H:%M:%S UTC"))
    stamp = escape(moment.isoformat(timespec="seconds").replace("+00:00", "Z"))
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>KDMR Tuner run {rid}: deleted</title><style>{STYLE}</style></head>
<body>
<h1>This run was deleted</h1>
<p>KDMR Tuner run <code>{rid}</code> was deleted on <time datetime="{stamp}">{when}</time>.
Its page, its data and its offline copy are gone from this server.</p>
<p>Storing the same scenario again brings the run back under the same id.</p>
<p><a href="{escape(home)}/">Open the KDMR Tuner dashboard</a></p>
</body></html>
"""
