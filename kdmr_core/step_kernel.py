"""A velocity step's metrics and timing in one compiled pass, bit for bit the references.

The references are :func:`kdmr_core.metrics.step_metrics` (undershoot, reverse action,
overshoot, settling) and :func:`kdmr_core.step_info.velocity_step_info` (rise, peak and
settling times as python-control's ``step_info`` defines them). Together they cost mostly the
fixed overhead of ~40 numpy calls over the run's samples and ``step_info``'s figures the
metrics do not read; this pass reads the step's window once or twice.

Every result is a sample time, a difference of two, or an extremum of the references'
elementwise expressions, evaluated in the references' order without ``fastmath``, so the
figures are equal, not close (``tests/test_step_kernel.py`` holds them to both references
and to python-control's ``step_info`` on random responses). The windows are index ranges:
``t_s`` is a strictly increasing grid, so a time mask is a contiguous run. Inputs are a
run's own checked series (finite, strictly increasing ``t_s``, a step of non-zero size);
checking arguments is the references' job.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kdmr_core.step_info import RISE_LIMITS, SETTLING_BAND, StepInfo, velocity_step_info

#: StepMetrics' fields after (t_s, from_mps, to_mps): undershoot_mps, undershoot_duration_s,
#: overshoot_mps, overshoot_pct, settling_time_s (None: never settled).
StepFigures = tuple[float, float, float, float, float | None]

_NONE = -1
_INFO_NONE, _INFO_OK, _INFO_REFERENCE = 0, 1, 2


@njit(cache=True, inline="always", error_model="numpy")
def _first_at_or_after(t, value):  # noqa: ANN001, ANN202
    """Index of the first sample with t >= value (len(t) if none)."""
    for k in range(t.shape[0]):
        if t[k] >= value:
            return k
    return t.shape[0]


@njit(cache=True, inline="always", error_model="numpy")
def _positive(x):  # noqa: ANN001, ANN202
    """Python's max(0.0, x)."""
    return x if x > 0.0 else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _last_outside(y, lo, hi, shift, target, band):  # noqa: ANN001, ANN202
    """Last k in [lo, hi) with |(y[k] - shift) - target| > band, or _NONE."""
    last = _NONE
    for k in range(lo, hi):
        if abs((y[k] - shift) - target) > band:
            last = k
    return last


@njit(cache=True, inline="always", error_model="numpy")
def _first_abs_max(y, lo, hi, shift):  # noqa: ANN001, ANN202
    """np.argmax(np.abs(y[lo:hi] - shift)) as a global index (the first maximum)."""
    best, at = abs(y[lo] - shift), lo
    for k in range(lo + 1, hi):
        a = abs(y[k] - shift)
        if a > best:
            best, at = a, k
    return at


@njit(cache=True, nogil=True, error_model="numpy")
def _metrics(t, v, t_step, t_end, v_from, v_to, band):  # noqa: ANN001, ANN202
    """step_metrics' figures: (samples, undershoot, reverse_s, overshoot, settle or NaN)."""
    n = t.shape[0]
    lo = _first_at_or_after(t, t_step)
    hi = _first_at_or_after(t, t_end) if t_end < t[n - 1] else n
    if hi <= lo:
        return 0, 0.0, 0.0, 0.0, 0.0
    size = v_to - v_from
    direction = np.sign(size)
    v0 = v[lo]
    p_min = direction * (v[lo] - v0)
    b_max = direction * (v[lo] - v_to)
    first = _NONE
    for k in range(lo, hi):
        progress = direction * (v[k] - v0)
        p_min = min(p_min, progress)
        b_max = max(b_max, direction * (v[k] - v_to))
        if progress < 0 and first == _NONE:
            first = k
    reverse = 0.0
    if first != _NONE:
        first = max(first, lo + 1)
        stop = hi - 1
        for k in range(first, hi):
            if not direction * (v[k] - v0) < 0:
                stop = k
                break
        reverse = t[stop] - t[first - 1]
    last = _last_outside(v, lo, hi, 0.0, v_to, band * abs(size))
    if last == _NONE:
        settle = 0.0
    elif last == hi - 1:
        settle = math.nan
    else:
        settle = t[last + 1] - t[lo]
    return hi - lo, _positive(-p_min), reverse, _positive(b_max), settle


@njit(cache=True, nogil=True, error_model="numpy")
def _info(t, v, t_step, t_end, v_from, v_to, band, rise_lo, rise_hi):  # noqa: ANN001, ANN202
    """velocity_step_info's figures: (code, rise or NaN, peak_t, peak, settle or NaN)."""
    lo = _first_at_or_after(t, t_step)
    hi = _first_at_or_after(t, t_end)
    if hi <= lo:
        return _INFO_NONE, 0.0, 0.0, 0.0, 0.0
    size = v_to - v_from
    scale = abs(size)
    sgn = np.sign(size)
    p_max = (sgn * (v[lo] - v_from)) / scale
    for k in range(lo + 1, hi):
        p_max = max(p_max, (sgn * (v[k] - v_from)) / scale)
    if hi - lo > 1 and p_max >= rise_hi:  # python-control's step_info on (T, Y)
        lower_level, upper_level = rise_lo * size, rise_hi * size
        lower = upper = _NONE
        last = _NONE
        for k in range(lo, hi):
            y = v[k] - v_from
            if lower == _NONE and sgn * (y - lower_level) >= 0:
                lower = k
            if upper == _NONE and sgn * (y - upper_level) >= 0:
                upper = k
            if abs(y / size - 1) >= band:
                last = k
        if lower == _NONE or upper == _NONE:
            return _INFO_REFERENCE, 0.0, 0.0, 0.0, 0.0
        rise = (t[upper] - t_step) - (t[lower] - t_step)
        settled = lo if last == _NONE else last + 1
        settle = t[settled] - t_step if settled < hi else math.nan
    else:  # no rise: the metrics' own settling test
        rise = math.nan
        last = _last_outside(v, lo, hi, v_from, size, band * scale)
        t0 = t[lo] - t_step
        if last == _NONE:
            settle = t0 + 0.0
        elif last == hi - 1:
            settle = math.nan
        else:
            settle = t0 + ((t[last + 1] - t_step) - t0)
    at = _first_abs_max(v, lo, hi, v_from)
    return _INFO_OK, rise, t[at] - t_step, abs(v[at] - v_from), settle


def _optional(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def step_figures(t_s: np.ndarray, v: np.ndarray, t_step_s: float, t_end_s: float,
                 v_from: float, v_to: float,
                 band: float = SETTLING_BAND) -> StepFigures | None:
    """:func:`kdmr_core.metrics.step_metrics`' figures of one step; None: an empty window.

    Args:
        t_s: sample times [s], strictly increasing.
        v: the cart velocity [m/s], finite.
        t_step_s: the step instant [s].
        t_end_s: the next step's instant, or ``inf`` [s].
        v_from: command before the step [m/s].
        v_to: the new command [m/s], != v_from.
        band: the settling band, a fraction of |v_to - v_from| [-].
    """
    n, under, reverse, over, settle = _metrics(t_s, v, float(t_step_s), float(t_end_s),
                                               float(v_from), float(v_to), float(band))
    if n == 0:
        return None
    return (float(under), float(reverse), float(over), 100.0 * float(over) / abs(v_to - v_from),
            _optional(settle))


def step_timing(t_s: np.ndarray, v: np.ndarray, t_step_s: float, t_end_s: float,
                v_from: float, v_to: float, band: float = SETTLING_BAND) -> StepInfo | None:
    """:func:`kdmr_core.step_info.velocity_step_info` of one step; None: an empty window.

    The same arguments as :func:`step_figures`.
    """
    code, rise, peak_t, peak, settle = _info(t_s, v, float(t_step_s), float(t_end_s),
                                             float(v_from), float(v_to), float(band),
                                             *RISE_LIMITS)
    if code == _INFO_NONE:
        return None
    if code == _INFO_REFERENCE:  # rounding left the rise levels unreached: as the reference
        return velocity_step_info(t_s, v, t_step_s, v_from, v_to, band=band, t_end_s=t_end_s)
    return StepInfo(_optional(rise), float(peak_t), float(peak), _optional(settle), band)
