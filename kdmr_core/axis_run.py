"""One axis of a run: its model, LQR design, response, and what the real machine adds.

Steps (docs/model.md, 13-16):

1. the axis model's plant (:func:`kdmr_core.pendulum_equivalent.axis_plant`: the paper's point
   mass, or the inertia-equivalent pendulum) and its LQR design, or the report of a given
   gain ``<axis>.K`` on it (:func:`axis_design`);
2. the linear closed loop under the axis' controller (``continuous``: eq. (18) with K;
   ``discrete``: the lqrd gain sampled and held at ``control_rate_hz``): exact
   (:func:`kdmr_core.simulate.simulate_axis`, bit for bit today's, or
   :func:`kdmr_core.sampled.simulate_sampled_axis`) when the inputs are unlimited, else the
   compiled time-stepped loop with the inputs clipped
   (:func:`kdmr_core.axis_loop.simulate_axis_loop`, sampled and held too when discrete); on
   the arm loop's grid, and every ``stride``-th sample on the output grid;
3. its ZMP on the floor and the wheels' traction from it;
4. if asked, the nonlinear pendulum beside it (same gains, limits, command, output grid) and
   the peak deviation of its floor ZMP from the linear model's.

The arm follows the linear model (2), as in the paper: its mapping from the pendulum to the
end-effector is linearized too, and a nonlinear run is a check of that model, not a new plan.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from kdmr_core.arm.params import ArmParams
from kdmr_core.arrays import frozen
from kdmr_core.axis_kernels import floor_traction
from kdmr_core.axis_limits import AxisLimits
from kdmr_core.axis_loop import AxisLoopResponse, simulate_axis_loop
from kdmr_core.command import VelocityCommand
from kdmr_core.discrete import design_discrete_axis
from kdmr_core.errors import NumericalError, ParameterError
from kdmr_core.floor import FloorGeometry, axis_sign, cart_pendulum_zmp_m, floor_of
from kdmr_core.lqr import LqrDesign, design_axis, given_gain_design
from kdmr_core.metrics import axis_metrics
from kdmr_core.pendulum_equivalent import axis_plant
from kdmr_core.plant import Axis, Plant
from kdmr_core.registry import MetricValues
from kdmr_core.sampled import hold_steps, simulate_sampled_axis
from kdmr_core.scenario import AxisScenario
from kdmr_core.simulate import AxisResponse, closed_loop
from kdmr_core.traction import (
    TractionResponse,
    check_mu,
    lateral_traction,
    longitudinal_traction,
)

#: Series of each axis in a run's output, name suffix -> AxisResponse attribute.
AXIS_SERIES = (
    "v_mps", "v_des_mps", "accel_mps2", "phi_rad", "phi_dot_radps", "f_n", "tau_nm",
    "zmp_m", "zmp_norm",
)
#: Largest traction ratio a run reports [-]: where the driven axle carries (almost) nothing,
#: the floor ZMP at or past the front edge, the ratio is unbounded (tip-over says so) and JSON
#: cannot carry an infinity.
TRACTION_RATIO_CAP = 1e3
#: Series of the nonlinear pendulum (``<axis>.nonlinear.<name>``), when it runs.
NONLINEAR_SERIES = ("v_mps", "accel_mps2", "phi_rad", "f_n", "tau_nm", "zmp_norm",
                    "zmp_floor_norm")


@dataclass(frozen=True)
class NonlinearRun:
    """The nonlinear pendulum beside the linear model, on the output grid.

    Attributes:
        loop: its time-stepped run (pivot-plane ZMP ``s tau / N``, clipped inputs).
        zmp_floor_norm: its floor ZMP over the half span, the physical cart at h_c [-].
        zmp_deviation: peak |zmp_floor_norm - the linear model's| over both runs' valid
            samples [-].
    """

    loop: AxisLoopResponse
    zmp_floor_norm: np.ndarray
    zmp_deviation: float


@dataclass(frozen=True)
class AxisRun:
    """Design, responses and metrics of one axis.

    Attributes:
        design: the LQR design (on ``plant``).
        response: the linear model's response on the output grid (inputs clipped if limited),
            with its floor ZMP and traction in ``response.limits``.
        metrics: the ``pitch.*`` / ``roll.*`` metrics.
        plant: the axis model's plant: the scenario's, or its inertia-equivalent pendulum.
        loop: the time-stepped run behind ``response`` when the inputs are limited, else None
            (on the arm loop's grid).
        nonlinear: the nonlinear pendulum beside it, when asked for.
    """

    design: LqrDesign
    response: AxisResponse
    metrics: MetricValues
    plant: Plant
    loop: AxisLoopResponse | None = None
    nonlinear: NonlinearRun | None = None

    def series(self, axis: Axis) -> dict[str, np.ndarray]:
        """The axis' named series, ``<axis>.<name>``.

        The AXIS_SERIES, the floor ZMP, the traction ratio, and the nonlinear pendulum's
        ``<axis>.nonlinear.<name>`` when it ran.
        """
        out = {f"{axis}.{name}": getattr(self.response, name) for name in AXIS_SERIES}
        limits = self.response.limits
        if limits is not None:
            out[f"{axis}.zmp_floor_norm"] = limits.zmp_floor_norm
            out[f"{axis}.traction_ratio"] = limits.traction.traction_ratio
        if self.nonlinear is not None:
            loop = self.nonlinear.loop
            for name in NONLINEAR_SERIES[:-1]:
                out[f"{axis}.nonlinear.{name}"] = getattr(loop, name)
            out[f"{axis}.nonlinear.zmp_floor_norm"] = self.nonlinear.zmp_floor_norm
        return out


def every(response: AxisResponse, stride: int, t_s: np.ndarray) -> AxisResponse:
    """Every ``stride``-th sample of ``response``, on the grid ``t_s`` (read-only views)."""
    series = {f.name: getattr(response, f.name)[::stride] for f in fields(response)
              if isinstance(getattr(response, f.name), np.ndarray) and f.name != "t_s"}
    return replace(response, t_s=t_s, **series)


def check_finite(response: AxisResponse) -> None:
    """Refuse a response with a NaN or an infinity (no JSON can carry it, no plot show it).

    Raises:
        NumericalError: naming the axis, the first series and the instant that overflowed.
    """
    for name in AXIS_SERIES:
        values = getattr(response, name)
        if np.isfinite(values).all():
            continue
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise NumericalError(
                response.axis, f"the simulated {name} is not finite from t = "
                               f"{response.t_s[bad[0]]:g} s (overflow): the gains or the "
                               "command are too extreme for this plant")


def floor_zmp_m(plant: Plant, axis: Axis, floor: FloorGeometry, tau_nm: np.ndarray,
                f_n: np.ndarray, accel_mps2: np.ndarray,
                vertical_force_n: np.ndarray | None = None) -> np.ndarray:
    """The floor ZMP of an axis' motion with the *physical* cart at h_c [m].

    ``plant`` is the scenario's (not the axis model's): the inertia-equivalent pendulum moves
    part of m_p into its cart, but that part rides at the pivot, so the floor sees the
    physical cart m_c at h_c and the rest of the robot at and above the pivot
    (docs/model.md, 16); with the point mass the two plants are the same.
    """
    return cart_pendulum_zmp_m(axis, tau_nm, f_n, accel_mps2, plant.m_c_kg, plant.m_p_kg,
                               plant.g_mps2, floor, vertical_force_n)


def traction_of(plant: Plant, axis: Axis, t_s: np.ndarray, f_n: np.ndarray,
                zmp_floor_m: np.ndarray) -> TractionResponse:
    """The wheels' traction (docs/model.md, 14).

    The driven rear axle (pitch, on the polygon's rear edge) or all four tyres (roll) against
    mu N, N = (m_c + m_p) g; the ratio is capped at :data:`TRACTION_RATIO_CAP`.
    """
    weight = plant.total_mass_kg * plant.g_mps2
    if axis == "pitch":
        half = plant.half_span_pitch_m
        traction = longitudinal_traction(t_s, f_n, zmp_floor_m, weight, plant.wheel_friction,
                                         rear_x_m=-half, front_x_m=half)
    else:
        traction = lateral_traction(t_s, f_n, weight, plant.wheel_friction)
    ratio = traction.traction_ratio
    if ratio.max() <= TRACTION_RATIO_CAP:
        return traction
    return replace(traction, traction_ratio=frozen(np.minimum(ratio, TRACTION_RATIO_CAP)))


def floor_and_traction(plant: Plant, axis: Axis, floor: FloorGeometry, t_s: np.ndarray,
                       response: AxisResponse) -> tuple[np.ndarray, TractionResponse]:
    """The linear model's floor ZMP over the half span and the traction, in one pass.

    :func:`floor_zmp_m` and :func:`traction_of` compiled together
    (:func:`kdmr_core.axis_kernels.floor_traction`), bit for bit theirs.
    """
    h_p, h_c = floor.pivot_height_m, floor.cart_com_height_m
    half = plant.half_span_m(axis)
    weight = (plant.m_p_kg + plant.m_c_kg) * plant.g_mps2
    front, rear = half, -half
    zmp_floor_norm, load, required, available, ratio = floor_traction(
        response.tau_nm, response.f_n, response.accel_mps2, axis_sign(axis), h_p,
        (h_p - h_c) * plant.m_c_kg, weight, half, axis == "pitch",
        weight / (front - rear), front, check_mu(plant.wheel_friction), TRACTION_RATIO_CAP)
    return zmp_floor_norm, TractionResponse(frozen(t_s), load, required, available, ratio,
                                            check_mu(plant.wheel_friction))


def _read_only(values: np.ndarray) -> np.ndarray:
    """A result array of this module's own, made read-only (no copy: nobody else holds it)."""
    values.setflags(write=False)
    return values


def _limit(value: float | None) -> float:
    return np.inf if value is None else value


def run_axis(plant: Plant, axis: Axis, spec: AxisScenario, t_s: np.ndarray,
             t_loop_s: np.ndarray, stride: int,
             arm: ArmParams = ArmParams()) -> tuple[AxisRun, AxisResponse]:  # noqa: B008
    """One axis of a run: the run on the output grid ``t_s`` and its response on the loop's.

    Args:
        plant: the scenario's plant.
        axis: "pitch" or "roll".
        spec: the axis' weights, command, limits and whether to run the nonlinear pendulum.
        t_s: the output grid [s].
        t_loop_s: the arm loop's grid (``t_s`` refined ``stride`` times) [s].
        stride: loop samples per output sample.
        arm: the arm (its payload), whose moment of inertia the inertia-equivalent pendulum
            takes.

    Raises:
        ParameterError: an invalid field, named by its path (e.g. ``pitch.Q``).
        NumericalError: a response that overflowed, named by the axis.
    """
    model = axis_plant(plant, axis, arm)
    design = axis_design(model, axis, spec)
    command = VelocityCommand.from_breakpoints(spec.v_des, field=f"{axis}.v_des")
    floor = floor_of(plant)
    limits = (_limit(spec.f_max_n), _limit(spec.tau_max_nm))
    gain, hold = controller_gain(model, axis, spec, design, t_loop_s)
    loop = None
    with np.errstate(over="ignore", invalid="ignore"):  # reported below, by name
        if spec.limited:
            loop = simulate_axis_loop(model, axis, gain, command, t_loop_s, floor=floor,
                                      f_max_n=limits[0], tau_max_nm=limits[1],
                                      control_dt_s=hold)
            fine = loop.as_axis_response()
            finite = False
        elif hold is not None:
            fine = simulate_sampled_axis(model, axis, gain, hold, command, t_loop_s,
                                         field=f"{axis}.control_rate_hz")
            finite = False
        else:
            fine, finite = closed_loop(model, axis, design, command, t_loop_s)
    if not finite:
        check_finite(fine)
    response = fine if stride == 1 else every(fine, stride, t_s)
    half = plant.half_span_m(axis)
    zmp_floor_norm, traction = floor_and_traction(plant, axis, floor, t_s, response)
    nonlinear = None
    if spec.nonlinear:
        valid = len(t_s) if loop is None else (loop.valid - 1) // stride + 1
        nonlinear = _nonlinear(plant, model, axis, (gain, hold), command, t_s, floor, limits,
                               zmp_floor_norm, valid)
    status = "ok" if loop is None else loop.status
    saturated = (0.0, 0.0, 0.0) if loop is None else (
        loop.saturated_time_either_s, loop.saturated_time_f_s, loop.saturated_time_tau_s)
    response = replace(response, limits=AxisLimits(
        zmp_floor_norm, traction, saturated, status,
        None if nonlinear is None else nonlinear.zmp_deviation,
        None if nonlinear is None else nonlinear.loop.status))
    metrics = axis_metrics(response, command, plant.g_mps2, half, spec.settling_band)
    return AxisRun(design, response, metrics, model, loop, nonlinear), fine


def axis_design(model: Plant, axis: Axis, spec: AxisScenario) -> LqrDesign:
    """The axis' design on its model's plant: the LQR of Q, R, or the given gain's report.

    Raises:
        ParameterError: bad weights, an unstabilizable plant, or a given ``<axis>.K`` that
            does not stabilize this plant or asks for the discrete controller.
    """
    if spec.K is None:
        return design_axis(model, axis, spec.Q, spec.R)
    if spec.controller != "continuous":
        raise ParameterError(f"{axis}.K", "a given gain is a continuous controller's: set "
                                          f"{axis}.controller to continuous, or leave K "
                                          "null to hold the lqrd gain of Q, R")
    return given_gain_design(model, axis, spec.K, spec.Q, spec.R)


def controller_gain(model: Plant, axis: Axis, spec: AxisScenario, design: LqrDesign,
                    t_loop_s: np.ndarray) -> tuple[np.ndarray, float | None]:
    """The gain the axis runs and its hold period.

    (K, None) for the continuous controller, (K_d, T) for the discrete one: the lqrd gain at
    T = 1 / control_rate_hz.

    Raises:
        ParameterError: a rate that does not fit the loop's grid (named
            ``<axis>.control_rate_hz``; docs/model.md, 19).
    """
    if spec.controller == "continuous":
        return design.K, None
    field = f"{axis}.control_rate_hz"
    hold_steps(spec.control_period_s, float(t_loop_s[1] - t_loop_s[0]), float(t_loop_s[-1]),
               field)
    discrete = design_discrete_axis(model, axis, spec.Q, spec.R, spec.control_period_s,
                                    field_dt=field, checked=design.is_stable)
    return discrete.K, spec.control_period_s


def _nonlinear(plant: Plant, model: Plant, axis: Axis,
               controller: tuple[np.ndarray, float | None], command: VelocityCommand,
               t_s: np.ndarray, floor: FloorGeometry, limits: tuple[float, float],
               linear_floor_norm: np.ndarray, linear_valid: int) -> NonlinearRun:
    """The nonlinear pendulum with the linear run's controller, limits and command."""
    gain, hold = controller
    loop = simulate_axis_loop(model, axis, gain, command, t_s, nonlinear=True,
                              floor=floor, f_max_n=limits[0], tau_max_nm=limits[1],
                              control_dt_s=hold)
    zmp = _read_only(floor_zmp_m(plant, axis, floor, loop.tau_nm, loop.f_n, loop.accel_mps2,
                                 loop.vertical_force_n) / plant.half_span_m(axis))
    for name, values in (("zmp_floor_norm", zmp), *((n, getattr(loop, n))
                                                      for n in NONLINEAR_SERIES[:-1])):
        if not np.all(np.isfinite(values)):
            raise NumericalError(f"{axis}.nonlinear", f"the nonlinear pendulum's {name} is "
                                 "not finite (the floor carries no weight: N <= 0)")
    v = min(loop.valid, linear_valid)
    deviation = float(np.abs(zmp[:v] - linear_floor_norm[:v]).max())
    return NonlinearRun(loop, zmp, deviation)
