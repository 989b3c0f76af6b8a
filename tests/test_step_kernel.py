"""The compiled step pass equals step_metrics and velocity_step_info exactly.

References: :func:`kdmr_core.metrics.step_metrics` (numpy) and
:func:`kdmr_core.step_info.velocity_step_info` (python-control's ``step_info`` on the shifted
window). Responses: random second-order step responses (over- and underdamped, with a
right-half-plane zero's reverse action, ones that never reach 90 %), noisy ones, windows
ending between samples, on the last sample or past it, one-sample and empty windows.
Equality is exact: a run's metrics must not move by a bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.metrics import StepMetrics, step_metrics
from kdmr_core.step_info import velocity_step_info
from kdmr_core.step_kernel import step_figures, step_timing


def _response(rng: np.random.Generator, t: np.ndarray, t_step: float, v_from: float,
              v_to: float) -> np.ndarray:
    """A second-order step with a zero (reverse action when b < 0), plus optional noise."""
    zeta, wn, b = rng.uniform(0.1, 2.0), rng.uniform(0.5, 8.0), rng.uniform(-1.5, 1.5)
    s = np.clip(t - t_step, 0.0, None)
    wd = wn * np.sqrt(abs(1 - zeta**2)) + 1e-9
    if zeta < 1:
        env = np.exp(-zeta * wn * s)
        y = 1 - env * (np.cos(wd * s) + (zeta * wn - b * wn**2) / wd * np.sin(wd * s))
    else:
        y = 1 - np.exp(-wn * s) * (1 + wn * s) + b * wn * s * np.exp(-wn * s)
    y *= rng.choice([1.0, 1.0, 0.85])  # some never reach 90 %
    out = v_from + (v_to - v_from) * y
    out[t < t_step] = v_from
    if rng.uniform() < 0.3:
        out += rng.normal(size=t.size) * 0.02 * abs(v_to - v_from)
    return out


def _cases() -> list[tuple]:
    rng = np.random.default_rng(2024)
    t = np.arange(3001) * 1e-3
    cases = []
    for i in range(60):
        v_from, v_to = rng.uniform(-3, 3), rng.uniform(-3, 3)
        t_step = float(rng.choice([0.0, 0.5, 1.0, 1.2345, 2.9995, 3.0]))
        t_end = float(rng.choice([np.inf, t_step + 0.0004, t_step + 0.8, 3.0, 2.5005, 5.0]))
        v = _response(rng, t, t_step, v_from, v_to)
        cases.append((t, v, t_step, t_end, v_from, v_to, i))
    return cases


#: Settling bands: the default (2 %) and an axis' own settling_band, wider and narrower.
BANDS = [0.02, 0.05, 0.005]


@pytest.mark.parametrize("band", BANDS)
@pytest.mark.parametrize("case", _cases(), ids=lambda c: f"case{c[-1]}")
def test_step_figures_equal_step_metrics(case: tuple, band: float) -> None:
    t, v, t_step, t_end, v_from, v_to, _ = case
    ref = step_metrics(t, v, t_step, t_end, v_from, v_to, band=band)
    figures = step_figures(t, v, t_step, t_end, v_from, v_to, band)
    got = StepMetrics(t_step, v_from, v_to, *(figures or (0.0, 0.0, 0.0, 0.0, None)))
    assert got == ref
    for a, b in zip(got.__dict__.values(), ref.__dict__.values(), strict=True):
        assert type(a) is type(b) and repr(a) == repr(b)  # signed zeros too


@pytest.mark.parametrize("band", BANDS)
@pytest.mark.parametrize("case", _cases(), ids=lambda c: f"case{c[-1]}")
def test_step_timing_equals_velocity_step_info(case: tuple, band: float) -> None:
    t, v, t_step, t_end, v_from, v_to, _ = case
    got = step_timing(t, v, t_step, t_end, v_from, v_to, band)
    if not np.any((t >= t_step) & (t < t_end)):
        assert got is None
        return
    ref = velocity_step_info(t, v, t_step, v_from, v_to, band=band, t_end_s=t_end)
    assert got == ref
    for a, b in zip(got.__dict__.values(), ref.__dict__.values(), strict=True):
        assert type(a) is type(b) and repr(a) == repr(b)  # signed zeros too


def test_the_cases_cover_every_branch() -> None:
    """Not vacuous: risen and unrisen steps, settled and unsettled ones, reverse action, empty
    and one-sample windows all occur among the cases."""
    infos, figures = [], []
    for t, v, t_step, t_end, v_from, v_to, _ in _cases():
        infos.append(step_timing(t, v, t_step, t_end, v_from, v_to))
        figures.append(step_figures(t, v, t_step, t_end, v_from, v_to))
    present = [i for i in infos if i is not None]
    assert any(i.rise_time_s is None for i in present)
    assert any(i.rise_time_s is not None for i in present)
    assert any(i.settling_time_s is None for i in present)
    assert any(i.settling_time_s is not None for i in present)
    assert None in infos and None in figures
    assert any(f is not None and f[1] > 0 for f in figures)  # a reverse action
    assert any(f is not None and f[4] is None for f in figures)  # never settled
