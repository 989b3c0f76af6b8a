"""Response parts of a design's insight: poles, zeros, margins, Bode data, discrete gain, step.

They extend :class:`server.schemas.LqrResponse` (``POST /api/v1/lqr``, ``POST
/api/v1/lqr/bryson`` and a run's ``lqr`` block); the numbers come from
:mod:`kdmr_core.design_insight` (docs/model.md, section 12).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

Complex = tuple[float, float]
InputName = Literal["f", "tau"]


class PoleOut(BaseModel):
    """A closed-loop pole with its damping ratio and natural frequency."""

    re: float = Field(description="real part [1/s]")
    im: float = Field(description="imaginary part [rad/s]")
    damping: float = Field(description="zeta = -re / |pole| [-]; 0 for a pole at the origin")
    natural_frequency_radps: float = Field(description="|pole| [rad/s]")


class DiscretePoleOut(PoleOut):
    """A pole z of the discrete closed loop.

    ``damping`` and ``natural_frequency_radps`` are those of its equivalent s-plane pole
    log(z) / dt_s, as MATLAB's ``damp`` reports them.
    """

    re: float = Field(description="real part of z [-]")
    im: float = Field(description="imaginary part of z [-]")
    magnitude: float = Field(description="|z| [-]; below 1 is stable")


class ChannelZerosOut(BaseModel):
    """Zeros of one open-loop channel, pole-zero pairs at the origin cancelled."""

    output: str = Field(description="output state: v_mps or phi_rad")
    input: str = Field(description="plant input: f_n or tau_nm")
    zeros: list[Complex] = Field(description="finite zeros [1/s], as [re, im]")
    rhp_zeros: list[Complex] = Field(description="those with re > 0: a step through this "
                                                 "channel starts the wrong way")
    poles: list[Complex] = Field(description="poles of the same transfer function [1/s]")
    cancelled_at_origin: int = Field(ge=0, description="pole-zero pairs at the origin "
                                                       "cancelled (a mode the input cannot "
                                                       "move or the output cannot see)")


class MarginsOut(BaseModel):
    """Margins of the loop broken at one plant input, the other input's loop closed."""

    input: InputName = Field(description="where the loop is broken: f or tau")
    gain_margin: float | None = Field(description="end of the stable gain interval nearest 1 "
                                                  "in ratio [-] (absolute, not dB; below 1: a "
                                                  "gain-reduction margin); null if infinite")
    gain_margin_lower: float | None = Field(description="largest destabilizing gain below 1 "
                                                        "[-]; null if none")
    gain_margin_upper: float | None = Field(description="smallest destabilizing gain above 1 "
                                                        "[-]; null if none (infinite)")
    phase_margin_deg: float | None = Field(description="phase margin [deg]; null without a "
                                                       "gain crossover")
    gain_crossover_radps: float | None = Field(description="where |L| = 1 [rad/s]")
    phase_crossover_radps: float | None = Field(description="where L is real negative for "
                                                            "gain_margin [rad/s] (0 possible)")
    disk_margin: float = Field(description="balanced (skew 0) disk margin alpha [-]")
    disk_margin_radps: float | None = Field(description="frequency of the worst disk [rad/s]; "
                                                        "null for the limit w -> inf")
    disk_gain_margin: float | None = Field(description="the disk's gain margin (2 + alpha) / "
                                                       "(2 - alpha) [-]; null if infinite")
    disk_phase_margin_deg: float = Field(description="the disk's phase margin 2 atan(alpha/2) "
                                                     "[deg]")


class BodeMarkerOut(BaseModel):
    """A margin's point on the Bode curve."""

    kind: Literal["gain_crossover", "phase_crossover", "disk_margin"] = Field(
        description="gain_crossover (|L| = 1), phase_crossover (L real negative) or "
                    "disk_margin (the worst disk)")
    omega_radps: float = Field(description="its frequency [rad/s] (a phase crossover may be 0)")
    magnitude_db: float | None = Field(description="20 log10 |L| [dB]; null where |L| = 0")
    phase_deg: float = Field(description="arg L on the curve's branch [deg]")


class LoopResponseOut(BaseModel):
    """Frequency response of the loop broken at one input, for a Bode plot."""

    input: InputName = Field(description="where the loop is broken: f or tau")
    omega_radps: list[float] = Field(description="log-spaced frequencies [rad/s]")
    magnitude_db: list[float | None] = Field(description="20 log10 |L(jw)| [dB]; null where "
                                                         "|L| = 0")
    phase_deg: list[float] = Field(description="arg L(jw), unwrapped, -180 at the phase "
                                               "crossover [deg]")
    markers: list[BodeMarkerOut] = Field(description="the margins' points on the curve")


class DesignStepOut(BaseModel):
    """The continuous loop's answer to a 1 m/s velocity step at t = 0."""

    rise_time_s: float | None = Field(description="10-90 % rise time [s]; null if never at "
                                                  "90 %")
    peak_time_s: float = Field(description="time of the largest |v| [s]")
    settling_time_s: float | None = Field(description="until |v - 1| stays within "
                                                      "settling_band [s]; null if not in the "
                                                      "window")
    settling_band: float = Field(description="the band, a fraction of the step [-]")
    undershoot_mps: float = Field(description="reverse action per 1 m/s of step [m/s]")
    overshoot_pct: float = Field(description="overshoot in % of the step [%]")
    duration_s: float = Field(description="the simulated window [s]")
