"""The run listing's filters and orders, as one SQL query over the ``runs`` table.

Filters: every given tag (``json_each`` over ``tags_json``), a preset label, and a text found
in the name or the notes regardless of case (both sides case-folded by Python's
``str.casefold``, registered on each connection as SQL function ``casefold``, so "ß" finds
"SS" too). Orders: by creation, or by any scalar metric of the registry read in place with
``json_extract`` from ``metrics_json``, ascending or (a leading ``-``) descending; runs
without the metric (or with it null) come last, and ties go newest first. No row is loaded
into Python to filter or order it.

A page starts after the cursor run's position in the same filtered, ordered listing (a CTE
numbering it with ``ROW_NUMBER() OVER (ORDER BY ...)``), so ``before`` / ``next_before`` join
the pages up under every filter and order: each matching run is listed exactly once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

from kdmr_core.errors import ParameterError
from kdmr_core.metric_catalog import metric, scalar_metrics

#: The listing's default order: newest first.
SORT_DEFAULT = "-created_at"
#: The columns a listing reads (the summary of a run).
COLUMNS = ("id", "model_version", "created_at", "preset", "metrics_json", "name", "notes",
           "tags_json", "updated_at")


@cache
def sort_keys() -> tuple[str, ...]:
    """Every value ``sort`` takes: creation time and each scalar metric, both directions."""
    names = ["created_at", *(m.name for m in scalar_metrics())]
    return tuple(key for name in names for key in (name, f"-{name}"))


def check_sort(sort: str) -> str:
    """``sort`` if it is one of :func:`sort_keys`.

    Raises:
        ParameterError: any other value (field ``sort``; the message lists the allowed ones).
    """
    if sort not in sort_keys():
        metrics = ", ".join(m.name for m in scalar_metrics())
        raise ParameterError("sort", f"unknown sort key {sort!r}: use created_at or a scalar "
                                     "metric's dotted name, with a leading - for descending "
                                     f"(default {SORT_DEFAULT}); the metrics are {metrics}")
    return sort


@dataclass(frozen=True)
class RunFilter:
    """Which runs a listing holds and in which order.

    Attributes:
        tags: a run must carry every one of these tags (exact, case-sensitive).
        preset: only runs whose scenario started from this preset label.
        q: only runs whose name or notes contain this text, case-insensitively.
        sort: one of :func:`sort_keys` (checked when the filter is made).
    """

    tags: tuple[str, ...] = ()
    preset: str | None = None
    q: str | None = None
    sort: str = SORT_DEFAULT

    def __post_init__(self) -> None:
        check_sort(self.sort)

    def where(self) -> tuple[str, dict[str, Any]]:
        """The WHERE condition over ``runs`` and its named parameters."""
        terms, params = ["1"], {}
        for i, tag in enumerate(dict.fromkeys(self.tags)):
            terms.append(f"EXISTS (SELECT 1 FROM json_each(runs.tags_json) AS t "
                         f"WHERE t.value = :tag{i})")
            params[f"tag{i}"] = tag
        if self.preset is not None:
            terms.append("preset = :preset")
            params["preset"] = self.preset
        if self.q:
            terms.append("(instr(casefold(coalesce(name, '')), :q) > 0 OR "
                         "instr(casefold(coalesce(notes, '')), :q) > 0)")
            params["q"] = self.q.casefold()
        return " AND ".join(terms), params

    def order(self) -> tuple[str, dict[str, Any]]:
        """The ORDER BY terms (a total order: ``seq`` breaks every tie) and their parameters."""
        descending = self.sort.startswith("-")
        key = self.sort.removeprefix("-")
        if key == "created_at":
            return ("seq DESC" if descending else "seq ASC"), {}
        found = metric(key, field="sort")
        value = "json_extract(metrics_json, :metric_path)"
        return (f"{value} IS NULL, {value} {'DESC' if descending else 'ASC'}, seq DESC",
                {"metric_path": f'$."{found.prefix}"."{found.key}"'})


def page_query(listing: RunFilter, before: str | None,
               limit: int) -> tuple[str, dict[str, Any]]:
    """The SQL of one page: up to ``limit`` runs after run ``before`` (from the start if None).

    The rows hold :data:`COLUMNS`. A ``before`` that is not in the listing gives no rows
    (:func:`position_query` tells that apart from the last page).
    """
    where, params = listing.where()
    order, order_params = listing.order()
    cursor = "0" if before is None else "(SELECT pos FROM listing WHERE id = :before)"
    sql = (f"WITH listing AS (SELECT {', '.join(COLUMNS)}, ROW_NUMBER() OVER (ORDER BY "
           f"{order}) AS pos FROM runs WHERE {where}) "
           f"SELECT {', '.join(COLUMNS)} FROM listing WHERE pos > {cursor} "
           "ORDER BY pos LIMIT :limit")
    return sql, {**params, **order_params, "before": before, "limit": limit}


def position_query(listing: RunFilter, before: str) -> tuple[str, dict[str, Any]]:
    """The SQL that finds run ``before`` in the listing (a row if it is in, none if not)."""
    where, params = listing.where()
    return f"SELECT 1 FROM runs WHERE id = :before AND {where}", {**params, "before": before}
