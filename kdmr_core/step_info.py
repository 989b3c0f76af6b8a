"""Rise, peak and settling times of a velocity step given as sampled data.

python-control's ``step_info`` measures a response that starts at 0 at t = 0. A step of the
command from ``v_from`` to ``v_to`` at ``t_step_s`` is brought to that form by shifting: time
from the step instant, ``y - v_from``, final value ``v_to - v_from``. Then:

* rise time: from the first sample at or beyond 10 % of the step to the first at or beyond
  90 % (``RiseTimeLimits``, settable); None if the response never reaches the upper level;
* peak time: the first sample of the largest |y - v_from| (python-control's and MATLAB's
  definition; for a response without overshoot it is the end of the window);
* settling time: the first sample after which |y - v_to| stays below ``band`` x |step|
  (the band default 2 %, as :mod:`kdmr_core.metrics`); None if the last sample is outside.

All are sample times: their resolution is the sample period (no interpolation).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from kdmr_core.errors import ParameterError

#: Default settling band as a fraction of the step size.
SETTLING_BAND = 0.02
#: Default rise-time levels as fractions of the step.
RISE_LIMITS = (0.1, 0.9)


def settling_time(t_s: np.ndarray, y: np.ndarray, target: float, band: float) -> float | None:
    """Time from t_s[0] after which |y - target| <= band for good; None if never."""
    outside = np.flatnonzero(np.abs(y - target) > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == len(y) - 1:
        return None
    return float(t_s[last + 1] - t_s[0])



@dataclass(frozen=True)
class StepInfo:
    """Step-response timing of one step, measured from the step instant.

    Attributes:
        rise_time_s: time from the lower to the upper rise level [s]; None if never risen.
        peak_time_s: time of the largest |v - v_from| [s].
        peak_mps: that largest |v - v_from| [m/s].
        settling_time_s: time after which v stays within the band around v_to [s]; None if
            it has not settled by the end of the window.
        band: the settling band used, as a fraction of |v_to - v_from| [-].
    """

    rise_time_s: float | None
    peak_time_s: float
    peak_mps: float
    settling_time_s: float | None
    band: float

    def to_dict(self) -> dict[str, float | None]:
        """Plain floats (None for absent), e.g. for the metrics' JSON."""
        return dict(self.__dict__)


def _check(t_s: np.ndarray, y: np.ndarray, t_step_s: float, v_from: float, v_to: float,
           band: float, rise_limits: tuple[float, float]) -> None:
    if t_s.ndim != 1 or t_s.shape != y.shape or t_s.size == 0:
        raise ParameterError("y", f"must be a 1-D series the length of t_s ({t_s.shape}), "
                                  f"got shape {y.shape}")
    if not (np.all(np.isfinite(t_s)) and np.all(np.isfinite(y))):
        raise ParameterError("y", "t_s and y must be finite numbers")
    if np.any(np.diff(t_s) <= 0):
        raise ParameterError("t_s", "must be strictly increasing")
    for name, value in (("t_step_s", t_step_s), ("v_from", v_from), ("v_to", v_to)):
        if not np.isfinite(value):
            raise ParameterError(name, f"must be a finite number, got {value!r}")
    if v_to == v_from:
        raise ParameterError("v_to", "must differ from v_from: a step of size 0 has no timing")
    if not (np.isfinite(band) and 0 < band < 1):
        raise ParameterError("band", f"must be a fraction in (0, 1), got {band!r}")
    lo, hi = rise_limits
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi <= 1):
        raise ParameterError("rise_limits", f"must be 0 <= lower < upper <= 1, got {rise_limits}")


def velocity_step_info(t_s: np.ndarray, y: np.ndarray, t_step_s: float, v_from: float,
                       v_to: float, band: float = SETTLING_BAND, t_end_s: float | None = None,
                       rise_limits: tuple[float, float] = RISE_LIMITS) -> StepInfo:
    """Rise, peak and settling times of the step ``v_from -> v_to`` at ``t_step_s``.

    Args:
        t_s: sample times [s], strictly increasing.
        y: the response at those times (e.g. the cart velocity [m/s]).
        t_step_s: the step instant [s]; the window starts at the first sample at or after it.
        v_from: value before the step (the command's previous value) [m/s].
        v_to: the new command [m/s].
        band: settling band as a fraction of |v_to - v_from| [-], in (0, 1).
        t_end_s: end of the window (exclusive), e.g. the next step [s]; None: the last sample.
        rise_limits: lower and upper rise levels as fractions of the step [-].

    Raises:
        ParameterError: malformed series, a step of size 0, a band or levels out of range,
            or no sample in the window.
    """
    t_s, y = np.asarray(t_s, dtype=float), np.asarray(y, dtype=float)
    _check(t_s, y, t_step_s, v_from, v_to, band, rise_limits)
    inside = t_s >= t_step_s
    if t_end_s is not None:
        inside &= t_s < t_end_s
    if not inside.any():
        raise ParameterError("t_step_s", f"no sample in the window [{t_step_s}, {t_end_s})")
    T, Y = t_s[inside] - t_step_s, y[inside] - v_from
    size = v_to - v_from
    progress = np.sign(size) * Y / abs(size)
    if progress.size > 1 and progress.max() >= rise_limits[1]:
        info = ct.step_info(Y, T, yfinal=size, SettlingTimeThreshold=band,
                            RiseTimeLimits=rise_limits)
        rise: float | None = float(info["RiseTime"])
        settle = float(info["SettlingTime"])
        settle_s = settle if np.isfinite(settle) else None
        peak_t, peak = float(info["PeakTime"]), float(info["Peak"])
    else:
        # python-control's step_info needs the upper rise level to be reached (and more than
        # one sample); without it there is no rise time, and the settling test is the
        # metrics' own definition
        rise = None
        settled = settling_time(T, Y, size, band * abs(size))
        settle_s = None if settled is None else float(T[0] + settled)
        k = int(np.argmax(np.abs(Y)))
        peak_t, peak = float(T[k]), float(abs(Y[k]))
    return StepInfo(rise, peak_t, peak, settle_s, band)
