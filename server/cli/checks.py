"""``kdmr run --check 'pitch.zmp_margin_min_norm>=0.3'``: gate a CI job on a run's metrics.

A check names a scalar metric of the registry (:func:`kdmr_core.metric_catalog
.scalar_metrics`, the names of REST, CSV and studies), a comparison and a value: a number,
``true`` / ``false`` or a word (``arm.status==ok``). A metric that is null (a response that
never settled) fails every check but ``==null`` / ``!=null``. By default every run is also
checked for what makes a design unusable on the robot: the arm diverged, a tip-over (either
axis or the whole system) or a motor voltage over the supply.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from kdmr_core.errors import ParameterError
from kdmr_core.metric_catalog import flat_metrics, scalar_metrics

_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "<=": operator.le, ">=": operator.ge, "==": operator.eq, "!=": operator.ne,
    "<": operator.lt, ">": operator.gt}
_CHECK = re.compile(r"^\s*([a-z][a-z0-9_]*\.[a-z0-9_]+)\s*(<=|>=|==|!=|<|>)\s*(\S.*?)\s*$")

#: What every run must meet unless ``--no-default-checks``.
DEFAULT_CHECKS = ("arm.status==ok", "pitch.status==ok", "roll.status==ok",
                  "pitch.tipover==false", "roll.tipover==false", "arm.tipover==false",
                  "arm.voltage_limit_exceeded==false")


@dataclass(frozen=True)
class Check:
    """One comparison of a metric with a value."""

    text: str
    metric: str
    op: str
    value: float | bool | str | None

    def passes(self, metrics: Mapping[str, Any]) -> tuple[bool, Any]:
        """Whether the run's flat metrics pass, and the metric's value.

        ``==`` and ``!=`` compare like with like (a flag with a flag, a word with a word, a
        number with a number); an order needs two numbers, so a null metric fails it.
        """
        got = metrics.get(self.metric)
        if self.op in ("==", "!="):
            same = _kind(got) == _kind(self.value) and got == self.value
            return same == (self.op == "=="), got
        numbers = _kind(got) == _kind(self.value) == "number"
        return numbers and bool(_OPS[self.op](got, self.value)), got


def _kind(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "flag"
    return "number" if isinstance(value, int | float) else "word"


def parse_check(text: str, field: str = "--check") -> Check:
    """A :class:`Check` from ``METRIC OP VALUE``.

    Raises:
        ParameterError: naming ``field``: malformed, an unknown metric (the names are
            listed), or an order comparison with a word or a flag.
    """
    match = _CHECK.match(text)
    if match is None:
        raise ParameterError(field, f"{text!r} is not METRIC OP VALUE, e.g. "
                                    "'pitch.zmp_margin_min_norm>=0.3' (OP one of "
                                    f"{' '.join(_OPS)})")
    metric, op, raw = match.groups()
    known = {m.name for m in scalar_metrics()}
    if metric not in known:
        raise ParameterError(field, f"unknown metric {metric!r}; one of {', '.join(sorted(known))}")
    value = _value(raw)
    if op not in ("==", "!=") and (value is None or isinstance(value, bool | str)):
        raise ParameterError(field, f"{text!r}: {op} compares numbers, not {raw!r}")
    return Check(text.strip(), metric, op, value)


def _value(raw: str) -> float | bool | str | None:
    lowered = raw.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    if lowered in ("null", "none"):
        return None
    try:
        number = float(raw)
    except ValueError:
        return raw
    if not math.isfinite(number):
        raise ParameterError("--check", f"{raw!r} is not a finite number")
    return number


def evaluate(checks: list[Check],
             metrics: Mapping[str, Mapping[str, Any]]) -> list[tuple[Check, bool, Any]]:
    """Each check with whether the run passes it and the metric's value."""
    flat = flat_metrics(metrics)
    return [(c, *c.passes(flat)) for c in checks]
