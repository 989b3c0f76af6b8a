"""SALib's RBD-FAST first-order indices, batched: SALib's estimates, sooner.

:func:`SALib.analyze.rbd_fast.analyze` estimates S1 and its bootstrap confidence with one
periodogram per parameter and per resample (100 by default), metric by metric: most of a
robustness study's result phase (README). Here the series of
one parameter (every metric's, and every resample's) go through one periodogram of a 2-D
array, the resampling draws are the same calls of the same generator in the same order, and
the sort orders of the inputs (which depend on x alone) are computed once for every metric
of a study. So the estimator is SALib's, on the same resamples; the numbers agree with
SALib's to rounding (~1e-15 relative), not always to the bit: scipy's FFT transforms a batch
of rows with vector instructions whose rounding can differ from a single row's for lengths
with large prime factors (``tests/test_rbd_fast.py``). A study's own numbers are
deterministic: a seeded study reproduces them exactly.
"""

from __future__ import annotations

import numpy as np
from scipy import fft
from scipy.stats import norm

#: SALib's defaults: harmonics summed (the interference factor), bootstrap resamples, level.
HARMONICS, RESAMPLES, CONF_LEVEL = 10, 100, 0.95


def _order(x: np.ndarray) -> np.ndarray:
    """SALib's permute_outputs order of the samples, along the last axis."""
    idx = np.argsort(x, axis=-1)
    return np.concatenate([idx[..., ::2], idx[..., 1::2][..., ::-1]], axis=-1)


def _periodogram(x: np.ndarray) -> np.ndarray:
    """``scipy.signal.periodogram(x, axis=-1)[1]``, straight from the FFT.

    Its defaults: constant detrend, boxcar window, density scaling, one-sided. scipy's
    periodogram goes through its short-time FFT machinery (padding, slicing,
    detrending a frame at a time), a cost each study member's result phase paid.
    """
    n = x.shape[-1]
    spectrum = fft.rfft(x - x.mean(axis=-1, keepdims=True), axis=-1)
    pxx = (spectrum.real**2 + spectrum.imag**2) / n
    pxx[..., 1:-1 if n % 2 == 0 else None] *= 2  # one-sided: all but DC (and Nyquist)
    return pxx


def _s1(permuted: np.ndarray, m: int, n: int) -> np.ndarray:
    """compute_first_order then unskew_S1 of SALib, along the last axis."""
    pxx = _periodogram(permuted)
    s1 = np.sum(pxx[..., 1:m + 1], axis=-1) / np.sum(pxx[..., 1:], axis=-1)
    lamb = (2 * m) / n
    return s1 - lamb / (1 - lamb) * (1 - s1)


class RbdFast:
    """RBD-FAST of many outputs of the same input sample ``x`` (n, d) with one seed.

    ``analyze(y)`` is ``rbd_fast.analyze(problem, x, y, seed=seed)``'s (S1, S1_conf).
    """

    def __init__(self, x: np.ndarray, seed: int, harmonics: int = HARMONICS,
                 resamples: int = RESAMPLES, conf_level: float = CONF_LEVEL) -> None:
        self.x = np.asarray(x, dtype=float)
        self.m, self.conf_level = harmonics, conf_level
        n, d = self.x.shape
        rng = np.random.default_rng(seed)
        half = int(n * 0.5)
        self.order = [_order(self.x[:, i]) for i in range(d)]
        self.samples = []  # per parameter: the resample indices and their sort orders
        for i in range(d):
            idx = np.stack([rng.choice(n, replace=True, size=half) for _ in range(resamples)])
            self.samples.append((idx, np.take_along_axis(idx, _order(self.x[idx, i]), axis=-1)))

    def analyze(self, y: np.ndarray) -> tuple[list[float], list[float]]:
        """(S1, S1_conf) per parameter of the output ``y`` (n,)."""
        s1, conf = self.analyze_many(np.asarray(y, dtype=float)[None, :])
        return s1[0], conf[0]

    def analyze_many(self, ys: np.ndarray) -> tuple[list[list[float]], list[list[float]]]:
        """:meth:`analyze` of every row of ``ys`` (k, n): one periodogram per parameter."""
        ys = np.asarray(ys, dtype=float)
        k, n = ys.shape
        z = norm.ppf(0.5 + self.conf_level / 2.0)
        s1 = np.empty((k, len(self.order)))
        conf = np.empty((k, len(self.order)))
        for i, (order, (idx, resampled)) in enumerate(zip(self.order, self.samples,
                                                          strict=True)):
            s1[:, i] = _s1(ys[:, order], self.m, n)
            boot = _s1(ys[:, resampled], self.m, idx.shape[1])  # (k, resamples)
            conf[:, i] = z * boot.std(axis=-1, ddof=1)
        return ([[float(v) for v in row] for row in s1],
                [[float(v) for v in row] for row in conf])
