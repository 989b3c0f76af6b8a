"""What the real machine's limits add to one axis' response (docs/model.md, 13-15).

Carried by :class:`kdmr_core.simulate.AxisResponse` (``limits``) so that an axis' metrics
are a function of its response alone, whichever path made it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core.traction import TractionResponse


@dataclass(frozen=True)
class AxisLimits:
    """The floor ZMP, the traction, the clipping and the nonlinear check of one axis.

    Attributes:
        zmp_floor_norm: the linear model's ZMP on the floor over the half span [-].
        traction: the friction the wheels need against what they have.
        saturated_time_s: (f or tau, f, tau): time the LQR's demand exceeded a limit [s].
        status: "ok", or why the time-stepped loop stopped early.
        nonlinear_zmp_deviation: peak |floor ZMP, nonlinear - linear| / half span [-]; None:
            the nonlinear pendulum did not run.
        nonlinear_status: the nonlinear run's status; None: it did not run.
    """

    zmp_floor_norm: np.ndarray
    traction: TractionResponse
    saturated_time_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    status: str = "ok"
    nonlinear_zmp_deviation: float | None = None
    nonlinear_status: str | None = None
