"""Stability margins of the LQR loop broken at one plant input, the other input's loop closed.

With u = -K x (x_d = 0 does not change the loop) and the loop broken at input i, the signal
into the plant's input i is an external w, the controller's output there is ``-K_i x`` and the
other input j stays closed (``u_j = -K_j x``)::

    x' = (A - b_j K_j) x + b_i w,    y = K_i x,    closing w = -y restores the design,

so the loop transfer seen at input i is ``L_i(s) = K_i (sI - A + b_j K_j)^-1 b_i`` under
unity *negative* feedback, python-control's convention for ``stability_margins`` and
``disk_margins`` (docs/model.md, section 12).

Gain margin: a loop whose open loop is unstable (Model 1's force loop sees the pendulum) is
stable for gains k in (lower, upper) around 1; the closed loop with k L_i has a pole on the
imaginary axis exactly at the phase crossovers, k = 1 / |L_i(j w_pc)|. We report both ends
(``None`` for none: the end is 0 or infinity) and, as ``gain_margin``, the one nearest 1 in
ratio, python-control's rule. Crossings where |L_i| is infinite (an open-loop pole on the axis,
k = 0) are not margins and are dropped. An LQR with diagonal R guarantees lower <= 1/2 and no
upper end, and a phase margin of at least 60 deg in each channel.

Disk margin: the balanced (skew 0) disk margin alpha = 1 / max_w |S(jw) - 1/2|, S = 1/(1 + L),
python-control's ``disk_margins`` definition evaluated from L's polynomials on a dense grid,
refined around its minimum. The loop
then tolerates simultaneous gain and phase changes inside the disk: gains in
[(2 - alpha)/(2 + alpha), (2 + alpha)/(2 - alpha)] and phases up to 2 atan(alpha/2).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import control as ct
import numpy as np

from kdmr_core.arrays import frozen
from kdmr_core.insight import siso_transfer

InputName = Literal["f", "tau"]
#: The plant inputs in the order of u = [f_n, tau_nm].
INPUTS: tuple[InputName, InputName] = ("f", "tau")
#: Points of the dense grid the disk margin is searched on (before refinement).
DISK_GRID_POINTS = 2000
#: Decades added below the slowest and above the fastest characteristic frequency.
RANGE_DECADES = 1.0


def loop_transfer(A: np.ndarray, B: np.ndarray, K: np.ndarray, i: int) -> ct.TransferFunction:
    """L_i(s) = K_i (sI - A + b_j K_j)^-1 b_i, the loop broken at input i (module docstring).

    Args:
        A: plant matrix (n x n).
        B: input matrix (n x 2).
        K: gain of u = K (x_d - x) (2 x n).
        i: the input where the loop is broken (0: f, 1: tau).
    """
    if i not in (0, 1):
        raise ValueError(f"input index must be 0 or 1, got {i!r}")
    j = 1 - i
    A_j = A - np.outer(B[:, j], K[j])
    return siso_transfer(A_j, B[:, i], K[i])


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one broken loop (infinite or absent values are None).

    Attributes:
        input: where the loop is broken, ``"f"`` or ``"tau"``.
        gain_margin: the end of the stable gain interval nearest 1 in ratio [-] (absolute,
            not dB; < 1 is a gain-reduction margin); None when the interval is (0, inf).
        gain_margin_lower: largest destabilizing gain below 1 [-]; None if none (0).
        gain_margin_upper: smallest destabilizing gain above 1 [-]; None if none (inf).
        phase_margin_deg: python-control's phase margin at the gain crossover of smallest
            |margin| [deg]; None with no gain crossover.
        gain_crossover_radps: where |L| = 1 for that margin [rad/s]; None if none.
        phase_crossover_radps: where L is real negative for ``gain_margin`` [rad/s] (may be
            0: a real pole crossing the origin); None if none.
        disk_margin: balanced (skew 0) disk margin alpha [-].
        disk_margin_radps: frequency of the worst disk [rad/s] (0 possible); None when it
            is the limit w -> inf.
        disk_gain_margin: the disk's gain margin (2 + alpha)/(2 - alpha) [-] (its reduction
            margin is the inverse); None when alpha >= 2 (infinite, to rounding).
        disk_phase_margin_deg: the disk's phase margin [deg].
    """

    input: InputName
    gain_margin: float | None
    gain_margin_lower: float | None
    gain_margin_upper: float | None
    phase_margin_deg: float | None
    gain_crossover_radps: float | None
    phase_crossover_radps: float | None
    disk_margin: float
    disk_margin_radps: float | None
    disk_gain_margin: float | None
    disk_phase_margin_deg: float

    def to_dict(self) -> dict[str, object]:
        """The REST shape (``input, gain_margin, phase_margin_deg, ...``; None for inf)."""
        return dict(self.__dict__)


def frequency_range(L: ct.TransferFunction, extra_radps: object = ()) -> tuple[float, float]:
    """[w_lo, w_hi] covering L's poles and zeros and ``extra_radps`` [rad/s].

    Whole decades, :data:`RANGE_DECADES` beyond the slowest and the fastest nonzero
    characteristic frequency (0.01 .. 100 rad/s if there is none).
    """
    num, den = np.atleast_1d(L.num[0][0]), np.atleast_1d(L.den[0][0])
    roots = np.concatenate([np.roots(den), np.roots(num)])  # L.poles(), L.zeros() of a SISO TF
    freqs = np.concatenate([np.abs(roots), np.abs(np.ravel(np.asarray(extra_radps, float)))])
    freqs = freqs[np.isfinite(freqs) & (freqs > 0)]
    if freqs.size == 0:
        return 1e-2, 1e2
    lo = np.floor(np.log10(freqs.min())) - RANGE_DECADES
    hi = np.ceil(np.log10(freqs.max())) + RANGE_DECADES
    return float(10.0**lo), float(10.0**hi)


def balanced_disk_alpha(num: np.ndarray, den: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """alpha(w) = 1 / |S(jw) - 1/2| = 2 |den + num| / |den - num| at s = jw, vectorized.

    S = 1 / (1 + L) with L = num / den gives S - 1/2 = (den - num) / (2 (den + num)): the same
    quantity python-control's ``disk_margins`` evaluates at skew 0 (a test holds the two
    together), from two polynomial evaluations instead of a state-space solve per frequency
    (far faster, which the dashboard's latency needs). Where den = num the loop is exactly
    at L = 1 and alpha is infinite.
    """
    s = 1j * np.asarray(omega, dtype=float)
    d, n = np.polyval(den, s), np.polyval(num, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = 2.0 * np.abs(d + n) / np.abs(d - n)
    return np.where(np.isnan(alpha), np.inf, alpha)


def _disk(L: ct.TransferFunction, w_lo: float, w_hi: float) -> tuple[float, float | None]:
    """(alpha, w) of the worst balanced disk over w in [0, inf] (w None: the limit w -> inf).

    :func:`balanced_disk_alpha` on 0 and a log grid over [w_lo, w_hi], refined between the
    neighbours of the grid's minimum; the limit w -> inf is S(inf) = 1 / (1 + L(inf)).
    """
    num, den = np.atleast_1d(L.num[0][0]), np.atleast_1d(L.den[0][0])
    omega = np.concatenate([[0.0], np.logspace(np.log10(w_lo), np.log10(w_hi),
                                               DISK_GRID_POINTS)])
    dm = balanced_disk_alpha(num, den, omega)
    k = int(np.argmin(dm))
    lo, hi = omega[max(k - 1, 0)], omega[min(k + 1, omega.size - 1)]
    fine = np.linspace(lo, hi, 401) if lo == 0 else np.logspace(np.log10(lo), np.log10(hi), 401)
    dm = balanced_disk_alpha(num, den, fine)
    k = int(np.argmin(dm))
    l_inf = num[0] / den[0] if num.size == den.size else 0.0
    alpha_inf = 1.0 / abs(1.0 / (1.0 + l_inf) - 0.5)
    if alpha_inf <= dm[k]:
        return float(alpha_inf), None
    return float(dm[k]), float(fine[k])


def disk_gain_phase(alpha: float) -> tuple[float | None, float]:
    """Gain margin (2 + alpha)/(2 - alpha) [-] (None if alpha >= 2) and phase 2 atan(alpha/2).

    The balanced disk's real-axis ends and its tangent angle (skew 0), the same figures as
    python-control's ``disk_margins`` (which gives the gain in dB). An alpha within 1e-12 of 2
    counts as 2 (an integrator's alpha = 2 computes as 2 - 4e-16: a gain of 4e15 is rounding).
    """
    gain = (2.0 + alpha) / (2.0 - alpha) if alpha < 2.0 * (1 - 1e-12) else None
    return gain, float(np.degrees(2.0 * np.arctan(alpha / 2.0)))


def margins(L: ct.TransferFunction, input_name: InputName,
            extra_radps: object = ()) -> LoopMargins:
    """Gain, phase and disk margins of the loop L under unity negative feedback.

    Args:
        L: loop transfer function (SISO, strictly proper).
        input_name: label of the input where the loop is broken.
        extra_radps: further frequencies the disk-margin search must cover [rad/s] (e.g.
            the closed-loop poles' natural frequencies).
    """
    gm, pm, _, w180, wc, _ = ct.stability_margins(L, returnall=True)
    gm, w180, pm, wc = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (gm, w180, pm, wc))
    real = np.isfinite(gm) & (gm > 0)
    gm, w180 = gm[real], w180[real]
    lower_set, upper_set = gm < 1.0, gm > 1.0
    lower = float(gm[lower_set].max()) if lower_set.any() else None
    upper = float(gm[upper_set].min()) if upper_set.any() else None
    chosen: float | None = None
    w_pc: float | None = None
    candidates = [g for g in (lower, upper) if g is not None]
    if np.any(gm == 1.0):
        candidates.append(1.0)
    if candidates:
        chosen = min(candidates, key=lambda g: abs(np.log(g)))
        w_pc = float(w180[gm == chosen].min())
    if pm.size:
        k = int(np.argmin(np.abs(pm)))
        pm_deg, w_gc = float(pm[k]), float(wc[k])
    else:
        pm_deg, w_gc = None, None
    crossings = [w for w in (w_pc, w_gc) if w]
    w_lo, w_hi = frequency_range(L, np.concatenate([np.ravel(np.asarray(extra_radps, float)),
                                                    np.asarray(crossings, float)]))
    alpha, w_disk = _disk(L, w_lo, w_hi)
    disk_gain, disk_phase = disk_gain_phase(alpha)
    return LoopMargins(
        input=input_name, gain_margin=chosen, gain_margin_lower=lower,
        gain_margin_upper=upper, phase_margin_deg=pm_deg, gain_crossover_radps=w_gc,
        phase_crossover_radps=w_pc, disk_margin=alpha, disk_margin_radps=w_disk,
        disk_gain_margin=disk_gain, disk_phase_margin_deg=disk_phase)


def input_margins(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> tuple[LoopMargins, ...]:
    """Margins of the loop broken at f and at tau in turn (the other one closed)."""
    return tuple(m for m, _ in input_loops(A, B, K, with_response=False))


def input_loops(A: np.ndarray, B: np.ndarray, K: np.ndarray, n_points: int = 200,
                with_response: bool = True
                ) -> tuple[tuple[LoopMargins, LoopResponse | None], ...]:
    """(margins, Bode data) of the loop broken at f, then at tau.

    Both cover the closed-loop poles of A - B K as well as the loop's own poles and zeros.
    """
    closed = np.abs(np.linalg.eigvals(A - B @ K))
    out = []
    for i, name in enumerate(INPUTS):
        L = loop_transfer(A, B, K, i)
        m = margins(L, name, closed)
        out.append((m, loop_frequency_response(L, m, n_points, closed) if with_response
                    else None))
    return tuple(out)


@dataclass(frozen=True)
class BodeMarker:
    """A point of the loop's frequency response to mark on a Bode plot.

    Attributes:
        kind: ``"gain_crossover"`` (|L| = 1, phase margin), ``"phase_crossover"`` (L real
            negative, gain margin) or ``"disk_margin"`` (the worst disk).
        omega_radps: its frequency [rad/s]; a phase crossover may be at 0 (plot it at the
            left edge of a log axis).
        magnitude, magnitude_db, phase_deg: |L|, 20 log10 |L| and the phase on the same
            branch as the curve.
    """

    kind: Literal["gain_crossover", "phase_crossover", "disk_margin"]
    omega_radps: float
    magnitude: float
    magnitude_db: float
    phase_deg: float


@dataclass(frozen=True)
class LoopResponse:
    """Frequency response of a broken loop, decimated for plotting.

    Attributes:
        input: ``"f"`` or ``"tau"``.
        omega_radps: log-spaced frequencies [rad/s].
        magnitude: |L(jw)| [-].
        magnitude_db: 20 log10 |L(jw)| [dB].
        phase_deg: arg L(jw), unwrapped, shifted by whole turns so that the phase at the
            reported phase crossover is -180 (else at the gain crossover, else at the lowest
            frequency) lies in (-270, 90] [deg].
        markers: the margins' points on the same curve.
    """

    input: InputName
    omega_radps: np.ndarray
    magnitude: np.ndarray
    magnitude_db: np.ndarray
    phase_deg: np.ndarray
    markers: tuple[BodeMarker, ...]


def loop_frequency_response(L: ct.TransferFunction, m: LoopMargins, n_points: int = 200,
                            extra_radps: object = ()) -> LoopResponse:
    """|L|, dB and phase on ``n_points`` log-spaced frequencies, with the margins' markers.

    The range covers L's poles and zeros, the crossovers, the worst disk and ``extra_radps``
    (e.g. the closed-loop poles' natural frequencies) (:func:`frequency_range`).
    """
    if n_points < 2:
        raise ValueError(f"n_points must be at least 2, got {n_points}")
    marks: list[tuple[str, float]] = [
        (kind, w) for kind, w in (("phase_crossover", m.phase_crossover_radps),
                                  ("gain_crossover", m.gain_crossover_radps),
                                  ("disk_margin", m.disk_margin_radps)) if w is not None]
    w_lo, w_hi = frequency_range(L, np.concatenate([np.ravel(np.asarray(extra_radps, float)),
                                                    [w for _, w in marks]]))
    grid = np.logspace(np.log10(w_lo), np.log10(w_hi), n_points)
    omega = np.concatenate([grid, [w for _, w in marks]])
    order = np.argsort(omega, kind="stable")
    resp = np.asarray(L(1j * omega[order]), dtype=complex)
    phase = np.empty_like(omega)
    phase[order] = np.degrees(np.unwrap(np.angle(resp)))
    mag = np.empty_like(omega)
    mag[order] = np.abs(resp)
    ref = next((n_points + k for k, (kind, _) in enumerate(marks)
                if kind in ("phase_crossover", "gain_crossover")), int(order[0]))
    phase -= 360.0 * np.ceil((phase[ref] - 90.0) / 360.0)
    with np.errstate(divide="ignore"):
        db = 20.0 * np.log10(mag)
    markers = tuple(BodeMarker(kind, float(w), float(mag[n_points + k]),  # type: ignore[arg-type]
                               float(db[n_points + k]), float(phase[n_points + k]))
                    for k, (kind, w) in enumerate(marks))
    return LoopResponse(m.input, frozen(grid), frozen(mag[:n_points]), frozen(db[:n_points]),
                        frozen(phase[:n_points]), markers)
