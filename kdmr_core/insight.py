"""Poles and zeros as a control engineer reads them: damping, natural frequency, channels.

* :func:`pole_table`: each pole with its damping ratio and natural frequency,
  ``zeta = -Re(lambda) / |lambda|``, ``omega_n = |lambda|`` [rad/s] (python-control's ``damp``
  definition). A pole at the origin has omega_n = 0 and **zeta = 0**: the formula is 0/0 there;
  the mode neither decays nor grows, like every pole on the imaginary axis (zeta = 0), while the
  limits +-1 of a real pole approaching the origin from either side would claim damping or
  instability it does not have.
* :func:`channel_zeros`: the zeros of the cart + pendulum's input-output channels (v and phi
  from f and tau), with the pole-zero pairs at the origin cancelled (docs/model.md, section 12).
* :func:`siso_transfer`: ``c (sI - A)^-1 b`` as a python-control transfer function whose
  rounding-level coefficients are snapped to zero, so that a structural integrator stays an
  exact integrator and a structural relative degree stays exact.

A pole or zero within :data:`ORIGIN_RTOL` of the system's frequency scale from the origin is
taken as *at* the origin: in this plant that is the momentum mode (v does not feed back into
the dynamics and tau cannot change the total momentum), which is exactly at 0 in exact
arithmetic and ~1e-15 rad/s after rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from kdmr_core.arrays import frozen
from kdmr_core.plant import INPUT_NAMES, STATE_NAMES

#: Roots closer to the origin than this times the frequency scale are at the origin.
ORIGIN_RTOL = 1e-10


@dataclass(frozen=True)
class Pole:
    """One pole with its damping ratio and natural frequency.

    Attributes:
        re: real part [1/s].
        im: imaginary part [rad/s].
        damping: zeta = -re / |pole| [-]; 0 for a pole at the origin (module docstring).
        natural_frequency_radps: |pole| [rad/s].
    """

    re: float
    im: float
    damping: float
    natural_frequency_radps: float

    def to_dict(self) -> dict[str, float]:
        """The REST shape ``{re, im, damping, natural_frequency_radps}``."""
        return {"re": self.re, "im": self.im, "damping": self.damping,
                "natural_frequency_radps": self.natural_frequency_radps}


def pole_table(poles: np.ndarray) -> tuple[Pole, ...]:
    """Damping ratio and natural frequency of each pole, slowest first.

    Sorted by natural frequency, then by imaginary part (a conjugate pair: negative first).
    A pole within :data:`ORIGIN_RTOL` x the largest |pole| of the origin is reported as exactly
    0 (re = im = omega_n = zeta = 0).
    """
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size == 0:
        return ()
    scale = float(np.abs(p).max())
    out: list[Pole] = []
    for lam in p:
        wn = float(abs(lam))
        if wn <= ORIGIN_RTOL * scale:
            out.append(Pole(0.0, 0.0, 0.0, 0.0))
        else:
            out.append(Pole(float(lam.real), float(lam.imag), float(-lam.real / wn), wn))
    return tuple(sorted(out, key=lambda q: (q.natural_frequency_radps, q.im)))


def _snap(coeffs: np.ndarray, omega_s: float) -> np.ndarray:
    """Zero the coefficients of ``sum c_k s^k`` that are rounding noise at the scale omega_s.

    ``coeffs`` is highest power first. A coefficient is noise when its term at |s| = omega_s,
    ``|c_k| omega_s^k``, is below :data:`ORIGIN_RTOL` x the largest term: the trailing ones are
    roots at the origin, the leading ones roots at infinity (a relative degree).
    """
    c = np.array(coeffs, dtype=float)
    k = np.arange(c.size - 1, -1, -1, dtype=float)
    terms = np.abs(c) * omega_s**k
    if terms.max() == 0:
        return c
    noise = terms <= ORIGIN_RTOL * terms.max()
    # only runs at either end: a small coefficient in the middle is genuine
    for idx in (range(c.size), range(c.size - 1, -1, -1)):
        for i in idx:
            if not noise[i]:
                break
            c[i] = 0.0
    return c


def _char_poly(A: np.ndarray) -> np.ndarray:
    """Coefficients of det(sI - A), highest power first (Faddeev-LeVerrier).

    Exact for n <= 3 up to rounding; no eigenvalues involved.
    """
    n = A.shape[0]
    coeffs = np.zeros(n + 1)
    coeffs[0] = 1.0
    M = np.zeros_like(A)
    for k in range(1, n + 1):
        M = A @ M + coeffs[k - 1] * np.eye(n)
        coeffs[k] = -np.trace(A @ M) / k
    return coeffs


def siso_transfer(A: np.ndarray, b: np.ndarray, c: np.ndarray) -> ct.TransferFunction:
    """``c (sI - A)^-1 b`` with noise snapped and pole-zero pairs at the origin cancelled.

    Denominator det(sI - A); numerator ``c adj(sI - A) b = det(sI - A + b c) - det(sI - A)``
    (the matrix determinant lemma), both by :func:`_char_poly`: the same polynomials as
    python-control's ``ss2tf`` (a test compares them) at a tenth of its cost. The
    coefficients are then cleaned by :func:`_snap` at the frequency scale max |eig(A)| and
    common factors of s removed.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    b, c = np.reshape(np.asarray(b, dtype=float), n), np.reshape(np.asarray(c, dtype=float), n)
    den = _char_poly(A)
    num = (_char_poly(A - np.outer(b, c)) - den)[1:]
    omega_s = float(np.abs(np.linalg.eigvals(A)).max()) if n else 1.0
    omega_s = omega_s if omega_s > 0 else 1.0
    num, den = _snap(num, omega_s), _snap(den, omega_s)
    num, den = np.trim_zeros(num, "f"), np.trim_zeros(den, "f")
    if num.size == 0:
        return ct.tf([0.0], [1.0])
    common = min(num.size - np.trim_zeros(num, "b").size, den.size - np.trim_zeros(den, "b").size)
    if common:
        num, den = num[:-common], den[:-common]
    return ct.tf(num, den)


@dataclass(frozen=True)
class ChannelZeros:
    """Zeros and poles of one input-output channel of the linear model.

    Attributes:
        output: state name of the output (e.g. ``"v_mps"``).
        input: input name (``"f_n"`` or ``"tau_nm"``).
        zeros: finite zeros after cancelling pole-zero pairs at the origin [1/s].
        poles: poles of the same (cancelled) transfer function [1/s].
        cancelled_at_origin: number of pole-zero pairs at the origin cancelled (a mode at 0
            that the input cannot move or the output cannot see).
    """

    output: str
    input: str
    zeros: np.ndarray
    poles: np.ndarray
    cancelled_at_origin: int

    @property
    def name(self) -> str:
        """``"<output> from <input>"``, e.g. ``"v_mps from f_n"``."""
        return f"{self.output} from {self.input}"

    @property
    def rhp_zeros(self) -> np.ndarray:
        """Zeros with Re > 0: a step through this channel starts the wrong way."""
        return self.zeros[self.zeros.real > 0]


#: (output index, input index) of the channels :func:`channel_zeros` reports.
CHANNELS = ((0, 0), (0, 1), (1, 0), (1, 1))


def channel_zeros(A: np.ndarray, B: np.ndarray) -> tuple[ChannelZeros, ...]:
    """Zeros of v and phi from f and from tau (docs/model.md, section 12).

    For the cart + pendulum: v from f has zeros +-sqrt(g/l) (the right-half-plane one is the
    reverse action); v from tau has a single zero at the origin, after cancelling the momentum
    mode that tau cannot move (a torque cannot hold a velocity); phi from f and phi from tau
    have none (relative degree 2), the origin mode being invisible in phi.
    """
    out: list[ChannelZeros] = []
    n = A.shape[0]
    for i, j in CHANNELS:
        tf = siso_transfer(A, B[:, j], np.eye(n)[i])
        cancelled = n - (np.atleast_1d(tf.den[0][0]).size - 1)
        out.append(ChannelZeros(
            output=STATE_NAMES[i], input=INPUT_NAMES[j],
            zeros=frozen(np.sort_complex(tf.zeros().astype(complex)), complex),
            poles=frozen(np.sort_complex(tf.poles().astype(complex)), complex),
            cancelled_at_origin=int(cancelled)))
    return tuple(out)
