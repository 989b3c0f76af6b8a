"""The metric registry: every figure of merit declared once, beside its computation.

A :class:`Metric` carries what every view needs: its dotted name as REST and CSV spell it
(``pitch.settling_time_s``, ``arm.voltage_peak_v``), its unit, a one-line description, which
direction is better, its pass / warn / fail thresholds where it has them, and how a table
shows it. A :class:`MetricGroup` collects the metrics of one part of a run (the axes share
one group, spelled ``pitch.*`` and ``roll.*``) with their computations::

    AXIS = MetricGroup("axis", prefixes=("pitch", "roll"))

    @AXIS.metric("s", better="lower", label="settling 2 % [s]", fmt="{:.2f}")
    def settling_time_s(c: AxisContext) -> float | None:
        '''Time until |v - v_des| stays within 2 % of the step.'''

The response schema, the dashboard's metrics panel, the CLI table, the run listing and the
studies (objectives, constraints, member columns) all read the groups, so a new metric is
one decorated function and its test. :mod:`kdmr_core.metric_catalog` lists every group.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass, is_dataclass, replace
from functools import cached_property
from typing import Any, Generic, Literal, TypeVar

C = TypeVar("C")
Better = Literal["lower", "higher"]
Verdict = Literal["pass", "warn", "fail", "info"]


@dataclass(frozen=True)
class Thresholds:
    """Where a value stops passing: ``warn`` and ``fail`` bounds on the worse side.

    For a ``better="lower"`` metric a value above ``warn`` warns and above ``fail`` fails;
    for ``"higher"`` below them. ``fail_if`` fails a value equal to it (a bool or a string
    such as a tip-over flag), ``pass_if`` fails every other value (a status), and
    ``none_is`` says what a missing value (``None``: e.g. never settled) means.
    """

    warn: float | None = None
    fail: float | None = None
    fail_if: object = None
    pass_if: object = None
    none_is: Verdict = "info"


@dataclass(frozen=True)
class Metric(Generic[C]):
    """One figure of merit of a run.

    Attributes:
        key: its name inside the group, with the unit suffix (``settling_time_s``).
        prefix: the group spelling in dotted names (``pitch``, ``roll``, ``arm``).
        unit: its unit (``"-"`` when it has none).
        description: what it is, in one line (the computing function's docstring).
        annotation: its Python / JSON type (``float``, ``float | None``, ``bool`` ...).
        better: which direction is better, if either.
        thresholds: its pass / warn / fail bounds, if it has them.
        label: how a table names it; None: not shown in tables.
        fmt: how a table writes it, after ``scale``.
        scale: display factor (e.g. 1000 for a value in metres shown in mm).
        row: metrics with the same row label are shown side by side in one table row.
        key_metric: shown in run listings.
        compute: the function of the group's context that computes it.
    """

    key: str
    prefix: str
    unit: str
    description: str
    annotation: Any
    better: Better | None
    thresholds: Thresholds | None
    label: str | None
    fmt: str
    scale: float
    row: str | None
    key_metric: bool
    compute: Callable[[C], Any]

    @cached_property
    def name(self) -> str:
        """The dotted name, as REST, CSV and study specs spell it.

        One string object a metric: a study task's rows share their keys, so its result
        pickles each name once (~3x smaller, ~2.4x faster to load).
        """
        return f"{self.prefix}.{self.key}"

    @property
    def scalar(self) -> bool:
        """True for a number, a flag or a text (a table cell, a study column)."""
        return self.annotation in _SCALARS

    def verdict(self, value: Any) -> Verdict:
        """Pass, warn or fail of ``value`` against the thresholds (info without them)."""
        t = self.thresholds
        if t is None:
            return "info"
        if value is None:
            return t.none_is
        if t.pass_if is not None:
            return "pass" if value == t.pass_if else "fail"
        if t.fail_if is not None and value == t.fail_if:
            return "fail"
        if isinstance(value, bool) or not isinstance(value, int | float):
            return "pass"
        sign = 1.0 if self.better == "lower" else -1.0
        if t.fail is not None and sign * (value - t.fail) > 0:
            return "fail"
        if t.warn is not None and sign * (value - t.warn) > 0:
            return "warn"
        return "pass"

    def text(self, value: Any) -> str:
        """The value as a table shows it."""
        if value is None:
            return "—"
        if isinstance(value, bool):
            return "yes" if value else "no"
        if isinstance(value, int) and self.annotation in (int, int | None):
            return str(value)
        if isinstance(value, int | float):
            return self.fmt.format(value * self.scale)
        return str(value)


_SCALARS = (float, float | None, bool, bool | None, int, int | None, str, str | None)


class MetricValues(Mapping[str, Any]):
    """The metrics of one group of one run: read-only, by key or as attributes."""

    def __init__(self, values: dict[str, Any]) -> None:
        self._values = values

    def __getitem__(self, key: str) -> Any:
        return self._values[key]

    def __getattr__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            raise AttributeError(key) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"MetricValues({self._values!r})"

    def __reduce__(self) -> tuple[type[MetricValues], tuple[dict[str, Any]]]:
        # pickled by its values: a run's result crosses to and from worker processes, and
        # unpickling an instance without ``_values`` would recurse in ``__getattr__``
        return MetricValues, (self._values,)

    def as_json(self) -> dict[str, Any]:
        """Plain JSON values: dataclasses as dicts, tuples as lists, floats finite or None."""
        return {k: _jsonable(v) for k, v in self._values.items()}


_PLAIN = (str, int, bool, type(None))


def _jsonable(value: Any) -> Any:
    kind = type(value)
    if kind in _PLAIN:  # the usual cases first: no dataclass or container checks
        return value
    if kind is float:
        if not math.isfinite(value):
            raise ValueError(f"a metric is not finite: {value!r}")
        return value
    if is_dataclass(value) and not isinstance(value, type):
        return _jsonable(asdict(value))
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"a metric is not finite: {value!r}")
    return value


class MetricGroup(Generic[C]):
    """The metrics of one part of a run, computed from one context object (type ``C``).

    Args:
        name: the group's name (``axis``, ``arm``).
        prefixes: how dotted names spell it; the axes' group has two (``pitch``, ``roll``).
        title: what the group is, for schemas and tables.
    """

    def __init__(self, name: str, prefixes: tuple[str, ...], title: str) -> None:
        self.name = name
        self.prefixes = prefixes
        self.title = title
        self._metrics: list[Metric[C]] = []

    def metric(self, unit: str, *, annotation: Any = float,
               better: Better | None = None, thresholds: Thresholds | None = None,
               label: str | None = None, fmt: str = "{:.3f}", scale: float = 1.0,
               row: str | None = None, key_metric: bool = False,
               ) -> Callable[[Callable[[C], Any]], Callable[[C], Any]]:
        """Declare the decorated function as a metric named after it (see :class:`Metric`).

        Its docstring is the metric's description.
        """

        def register(compute: Callable[[C], Any]) -> Callable[[C], Any]:
            self.declare(compute.__name__, unit, compute.__doc__ or "", compute,
                         annotation=annotation, better=better, thresholds=thresholds,
                         label=label, fmt=fmt, scale=scale, row=row, key_metric=key_metric)
            return compute

        return register

    def declare(self, key: str, unit: str, description: str, compute: Callable[[C], Any],
                **options: Any) -> None:
        """Declare a metric by name (the decorator's form, for metrics made by a function).

        ``options`` are :meth:`metric`'s keyword arguments.
        """
        text = " ".join(description.split())
        if not text:
            raise ValueError(f"metric {key!r} needs a description")
        if any(m.key == key for m in self._metrics):
            raise ValueError(f"metric {key!r} declared twice in group {self.name!r}")
        o = {"annotation": float, "better": None, "thresholds": None, "label": None,
             "fmt": "{:.3f}", "scale": 1.0, "row": None, "key_metric": False, **options}
        self._metrics.append(Metric(key, self.prefixes[0], unit, text, o["annotation"],
                                    o["better"], o["thresholds"], o["label"], o["fmt"],
                                    o["scale"], o["row"], o["key_metric"], compute))

    def table(self, prefix: str | None = None) -> tuple[Metric[C], ...]:
        """The metrics a table shows (those with a label), in declaration order."""
        return tuple(m for m in self.metrics(prefix) if m.label is not None)

    def metrics(self, prefix: str | None = None) -> tuple[Metric[C], ...]:
        """The group's metrics, in declaration order, named under ``prefix``."""
        p = prefix or self.prefixes[0]
        if p not in self.prefixes:
            raise KeyError(f"group {self.name!r} has no prefix {p!r}")
        return tuple(m if m.prefix == p else _renamed(m, p) for m in self._metrics)

    def compute(self, context: C) -> MetricValues:
        """Every metric of the group on ``context``, in declaration order."""
        return MetricValues({m.key: m.compute(context) for m in self._metrics})


def _renamed(metric: Metric[C], prefix: str) -> Metric[C]:
    return replace(metric, prefix=prefix)


@dataclass(frozen=True)
class TableRow:
    """One row of a metrics table: a metric, or the metrics that share a ``row`` label."""

    label: str
    metrics: tuple[Metric[Any], ...]

    def cell(self, values: Mapping[str, Any]) -> tuple[str, Verdict]:
        """The row's text for one column's values, and its worst verdict."""
        present = [m for m in self.metrics if m.key in values]
        if not present:
            return "—", "info"
        texts = [m.text(values[m.key]) for m in present]
        verdicts = [m.verdict(values[m.key]) for m in present]
        worst = max(verdicts, key=_SEVERITY.index)
        return " / ".join(texts), worst


_SEVERITY: tuple[Verdict, ...] = ("info", "pass", "warn", "fail")


def table_rows(group: MetricGroup[Any]) -> tuple[TableRow, ...]:
    """The rows a table shows of ``group``: its labelled metrics, grouped by ``row``."""
    rows: list[TableRow] = []
    for m in group.table():
        label = m.row or m.label or m.key
        if m.row is not None and rows and rows[-1].label == label:
            last = rows[-1]
            rows[-1] = TableRow(label, (*last.metrics, m))
        else:
            rows.append(TableRow(label, (m,)))
    return tuple(rows)
