"""One axis' design as a control engineer reads it: poles, zeros, margins, Bode, discrete gain.

:func:`axis_insight` gathers, for a continuous LQR design u = K (x_d - x) of eq. (18)-(21):

* the closed-loop poles with damping ratio and natural frequency (:func:`~kdmr_core.insight.
  pole_table`);
* the open-loop zeros of the channels v, phi from f, tau (:func:`~kdmr_core.insight.
  channel_zeros`; v from f has +-sqrt(g/l), the right-half-plane one is the reverse action);
* the margins of the loop broken at f and at tau in turn, the other closed, with the loop's
  frequency response for a Bode plot (:func:`~kdmr_core.margins.input_loops`);
* the lqrd gain at the controller's period with its discrete closed-loop poles
  (:func:`~kdmr_core.discrete.design_discrete`), each with the damping and natural frequency
  of its equivalent s-plane pole log(z) / dt, as MATLAB's ``damp`` reports a discrete system.

:func:`design_step` adds the timing of a unit velocity step of the continuous loop (rise,
peak and settling time at a chosen band, undershoot, overshoot), from the exact simulation of
:mod:`kdmr_core.simulate`. The REST API (``POST /api/v1/lqr``, a run's ``lqr`` block) and the
dashboard's Design tab both read these, so they cannot disagree (docs/model.md, section 12).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from kdmr_core.command import VelocityCommand
from kdmr_core.discrete import DiscreteLqr, design_discrete
from kdmr_core.insight import ChannelZeros, Pole, channel_zeros, pole_table
from kdmr_core.kept import KeptByValue
from kdmr_core.lqr import LqrDesign
from kdmr_core.margins import LoopMargins, LoopResponse, input_loops
from kdmr_core.metrics import step_metrics
from kdmr_core.plant import Axis, Plant, linear_model
from kdmr_core.simulate import simulate_axis
from kdmr_core.step_info import SETTLING_BAND, velocity_step_info

if TYPE_CHECKING:
    from kdmr_core.run import RunResult

#: Points of each loop's Bode data (log-spaced; the margins' markers come on top).
BODE_POINTS = 200
#: Samples of the unit-step simulation behind :func:`design_step`.
STEP_SAMPLES = 5000


@dataclass(frozen=True)
class DiscretePole:
    """A pole z of the discrete closed loop Phi - Gamma K_d.

    Attributes:
        re, im: z [-].
        magnitude: |z| [-]; < 1 is stable.
        damping: zeta of the equivalent s-plane pole log(z) / dt [-].
        natural_frequency_radps: |log(z)| / dt [rad/s].
    """

    re: float
    im: float
    magnitude: float
    damping: float
    natural_frequency_radps: float

    def to_dict(self) -> dict[str, float]:
        """The REST shape ``{re, im, magnitude, damping, natural_frequency_radps}``."""
        return dict(self.__dict__)


def discrete_pole_table(design: DiscreteLqr) -> tuple[DiscretePole, ...]:
    """The discrete poles, in the order of their equivalents' :func:`pole_table` rows."""
    z = np.asarray(design.poles_z, dtype=complex)
    s = np.asarray(design.poles_equivalent_s, dtype=complex)
    out = []
    for row in pole_table(s):
        k = int(np.argmin(np.abs(s - complex(row.re, row.im))))
        out.append(DiscretePole(float(z[k].real), float(z[k].imag), float(abs(z[k])),
                                row.damping, row.natural_frequency_radps))
    return tuple(out)


@dataclass(frozen=True)
class AxisInsight:
    """Everything :func:`axis_insight` reports for one axis (see the module docstring).

    Attributes:
        axis: ``"pitch"`` or ``"roll"``.
        poles: closed-loop poles of A - B K, slowest first.
        channel_zeros: zeros of v, phi from f, tau.
        margins: the loop broken at f, then at tau.
        loop_responses: their frequency responses (Bode data with the margins' markers).
        discrete: the lqrd design at the control period.
        discrete_poles: its closed-loop poles with their equivalents' damping and frequency.
    """

    axis: Axis
    poles: tuple[Pole, ...]
    channel_zeros: tuple[ChannelZeros, ...]
    margins: tuple[LoopMargins, ...]
    loop_responses: tuple[LoopResponse, ...]
    discrete: DiscreteLqr
    discrete_poles: tuple[DiscretePole, ...]

    @property
    def rhp_zeros(self) -> np.ndarray:
        """Right-half-plane zeros of v from f (the reverse action's zero, +sqrt(g/l))."""
        return self.channel_zeros[0].rhp_zeros


@lru_cache(maxsize=64)
def _zeros(plant: Plant, axis: Axis) -> tuple[ChannelZeros, ...]:
    """Channel zeros depend on the plant only: computed once per plant while weights move."""
    return channel_zeros(*linear_model(plant, axis))


def axis_insight(plant: Plant, axis: Axis, design: LqrDesign, Q: object, R: object,
                 control_period_s: float, bode_points: int = BODE_POINTS,
                 prefix: str | None = None) -> AxisInsight:
    """Poles, zeros, margins, Bode data and the discrete gain of one axis' design.

    Args:
        plant: the plant parameters.
        axis: ``"pitch"`` or ``"roll"``.
        design: the continuous design of ``Q``, ``R`` on this plant and axis, or a given
            gain's report (:func:`kdmr_core.lqr.given_gain_design`).
        Q: its state weight (for the discrete design).
        R: its input weight.
        control_period_s: the controller's period for the lqrd gain [s].
        bode_points: log-spaced points of each loop's frequency response.
        prefix: how errors name the axis' fields (default: the axis, e.g. ``pitch.Q``;
            ``""`` for bare ``Q``, ``control_rate_hz``).

    Raises:
        ParameterError: a bad period (named ``<prefix>.control_rate_hz``).
        NumericalError: no stabilizing discrete gain at that period.
    """
    A, B = linear_model(plant, axis)
    p = axis if prefix is None else prefix
    dot = "." if p else ""
    loops = input_loops(A, B, design.K, n_points=bode_points)
    discrete = design_discrete(A, B, Q, R, control_period_s, field_q=f"{p}{dot}Q",
                               field_r=f"{p}{dot}R", field_dt=f"{p}{dot}control_rate_hz",
                               checked=design.is_stable)
    return AxisInsight(
        axis=axis, poles=pole_table(design.closed_loop_poles), channel_zeros=_zeros(plant, axis),
        margins=tuple(m for m, _ in loops),
        loop_responses=tuple(r for _, r in loops if r is not None),
        discrete=discrete, discrete_poles=discrete_pole_table(discrete))


#: Most insights :func:`kept_axis_insight` keeps by value (each ~30 kB of Bode data).
INSIGHTS_KEPT = 64
_kept: KeptByValue[AxisInsight] = KeptByValue(INSIGHTS_KEPT)


def kept_axis_insight(plant: Plant, axis: Axis, design: LqrDesign, Q: object, R: object,
                      control_period_s: float, prefix: str | None = None) -> AxisInsight:
    """:func:`axis_insight`, kept by value (most of a design body's and the Design tab's cost).

    Keyed by everything it depends on: the plant, the axis, the gain K (a given gain is not
    the one the plant and weights design), Q, R, the period and how errors name fields. While
    a slider moves one axis, the other's insight costs nothing; a refusal is not kept.
    """
    try:
        key = (plant, axis, np.asarray(design.K, dtype=float).tobytes(),
               np.asarray(Q, dtype=float).tobytes(), np.asarray(R, dtype=float).tobytes(),
               float(control_period_s), prefix)
    except (TypeError, ValueError):  # not numbers: refused by name in axis_insight
        return axis_insight(plant, axis, design, Q, R, control_period_s, prefix=prefix)
    return _kept.get(key, lambda: axis_insight(plant, axis, design, Q, R, control_period_s,
                                               prefix=prefix))


def run_axis_insight(run: RunResult, axis: Axis) -> AxisInsight:
    """The insight of a run's axis: the gain it ran, on the plant its axis model designed on.

    The axis model's plant (an inertia-equivalent pendulum's when chosen), not the scenario's;
    the REST API's ``lqr`` block and the dashboard's Design tab both come from here.
    """
    spec = getattr(run.scenario, axis)
    part = run.axis(axis)
    return kept_axis_insight(part.plant, axis, part.design, spec.Q, spec.R,
                             spec.control_period_s)


@dataclass(frozen=True)
class DesignStep:
    """Timing of the continuous loop's answer to a 1 m/s velocity step at t = 0.

    The loop is linear, so every figure but the two in m/s is the same for any step size;
    those scale with it.

    Attributes:
        rise_time_s: 10-90 % rise time [s]; None if v never reaches 90 %.
        peak_time_s: time of the largest |v| [s].
        settling_time_s: time after which |v - 1| stays within ``settling_band`` [s]; None if
            not within the simulated window (long enough for the slowest pole to decay to a
            twentieth of the band).
        settling_band: the band, as a fraction of the step [-].
        undershoot_mps: deepest reverse action per 1 m/s of step [m/s].
        overshoot_pct: overshoot in % of the step [%].
        duration_s: the simulated window [s].
    """

    rise_time_s: float | None
    peak_time_s: float
    settling_time_s: float | None
    settling_band: float
    undershoot_mps: float
    overshoot_pct: float
    duration_s: float

    def to_dict(self) -> dict[str, float | None]:
        """The REST shape (None for absent)."""
        return dict(self.__dict__)


def design_step(plant: Plant, axis: Axis, design: LqrDesign,
                band: float = SETTLING_BAND) -> DesignStep:
    """Rise, peak and settling time, undershoot and overshoot of a unit step of ``design``.

    The window lasts until the slowest closed-loop mode (decay rate sigma) has fallen to
    band / 20: ln(20 / band) / sigma, sampled at :data:`STEP_SAMPLES` exact instants.

    Raises:
        ParameterError: a band outside (0, 1) (named ``band``).
    """
    sigma = float(np.min(-np.asarray(design.closed_loop_poles).real))
    duration = float(np.log(20.0 / band) / sigma) if 0 < band < 1 else 1.0
    t = np.linspace(0.0, duration, STEP_SAMPLES + 1)
    command = VelocityCommand((0.0,), (1.0,))
    v = simulate_axis(plant, axis, design, command, t).v_mps
    info = velocity_step_info(t, v, 0.0, 0.0, 1.0, band=band)
    shape = step_metrics(t, v, 0.0, float("inf"), 0.0, 1.0)
    return DesignStep(info.rise_time_s, info.peak_time_s, info.settling_time_s, band,
                      shape.undershoot_mps, shape.overshoot_pct, duration)
