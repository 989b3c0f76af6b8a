"""SALib's RBD-FAST first-order indices, batched: SALib's estimates, sooner.

:func:`SALib.analyze.rbd_fast.analyze` estimates S1 and its bootstrap confidence with one
periodogram per parameter and per resample (100 by default), metric by metric: most of a
robustness study's result phase (README). Here the series of
one parameter (every metric's, and every resample's) go through one matrix product with the
first harmonics' cosines and sines (S1 needs only those and the total power, which Parseval
gives from the series itself: :func:`_s1`), the resampling draws are the same calls of the
same generator in the same order, and the sort orders of the inputs (which depend on x
alone) are computed once for every metric of a study. So the estimator is SALib's, on the
same resamples; the numbers agree with SALib's to rounding (~1e-15 relative), not to the
bit (``tests/test_rbd_fast.py``). A study's own numbers are deterministic: a seeded study
reproduces them exactly. The parameters are estimated in parallel threads (numpy's gather,
subtraction and matrix product release the GIL: ~1.5x sooner on two cores, the same
numbers), since the cluster's workers idle while a study's result is computed.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np
from scipy.stats import norm

from server.admission import cores

#: SALib's defaults: harmonics summed (the interference factor), bootstrap resamples, level.
HARMONICS, RESAMPLES, CONF_LEVEL = 10, 100, 0.95
#: Most elements of one resampled block (metrics x resamples x samples) gathered at once:
#: a 15,000-member study's ~60 metrics would otherwise gather 360 MB a parameter.
BLOCK_ELEMENTS = 1 << 21


def _order(x: np.ndarray) -> np.ndarray:
    """SALib's permute_outputs order of the samples, along the last axis."""
    idx = np.argsort(x, axis=-1)
    return np.concatenate([idx[..., ::2], idx[..., 1::2][..., ::-1]], axis=-1)


@lru_cache(maxsize=16)
def _harmonics(n: int, m: int) -> np.ndarray:
    """(n, 2m): the cosines and sines of harmonics 1..m over n samples.

    A DFT's first m columns past DC, real and imaginary; each angle reduced exactly
    (j k mod n).
    """
    jk = np.outer(np.arange(n), np.arange(1, m + 1)) % n
    angle = 2 * np.pi * jk / n
    basis = np.concatenate([np.cos(angle), np.sin(angle)], axis=1)
    basis.flags.writeable = False  # kept and shared: read only
    return basis


def _s1(permuted: np.ndarray, m: int, n: int) -> np.ndarray:
    """compute_first_order then unskew_S1 of SALib, along the last axis.

    SALib's S1 is the periodogram's power in harmonics 1..m over its power in all but DC
    (``scipy.signal.periodogram``: constant detrend, one-sided, density). With X the DFT of
    the demeaned series d, that is (2/n) sum_{k<=m} |X_k|^2 over sum_{0<k<n} |X_k|^2 / n,
    and by Parseval the denominator is sum d^2 (X_0 = 0): m DFT coefficients, one matrix
    product, instead of every resample's whole FFT (m < n/2: no Nyquist bin among them).
    """
    d = permuted - permuted.mean(axis=-1, keepdims=True)
    coeffs = (d.reshape(-1, n) @ _harmonics(n, m)).reshape(*d.shape[:-1], 2 * m)
    power = np.einsum("...j,...j->...", coeffs, coeffs)
    s1 = 2.0 / n * power / np.einsum("...j,...j->...", d, d)
    lamb = (2 * m) / n
    return s1 - lamb / (1 - lamb) * (1 - s1)


class RbdFast:
    """RBD-FAST of many outputs of the same input sample ``x`` (n, d) with one seed.

    ``analyze(y)`` is ``rbd_fast.analyze(problem, x, y, seed=seed)``'s (S1, S1_conf);
    ``threads`` (default: the cores) estimate the parameters in parallel.
    """

    def __init__(self, x: np.ndarray, seed: int, harmonics: int = HARMONICS,
                 resamples: int = RESAMPLES, conf_level: float = CONF_LEVEL,
                 threads: int | None = None) -> None:
        self.x = np.asarray(x, dtype=float)
        self.m, self.conf_level = harmonics, conf_level
        self.threads = threads or cores()
        n, d = self.x.shape
        rng = np.random.default_rng(seed)
        half = int(n * 0.5)
        if 2 * harmonics >= half:
            raise ValueError(f"RBD-FAST of {harmonics} harmonics needs more than "
                             f"{4 * harmonics + 1} samples, not {n}")
        self.order = [_order(self.x[:, i]) for i in range(d)]
        # per parameter: each resample's sample indices in its sort order (the draws
        # themselves are not kept: 100 x n/2 int64 a parameter, 40 MB at 100,000 members)
        self.half = half
        self.samples = []
        for i in range(d):
            idx = np.stack([rng.choice(n, replace=True, size=half) for _ in range(resamples)])
            self.samples.append(np.take_along_axis(idx, _order(self.x[idx, i]), axis=-1))

    def analyze(self, y: np.ndarray) -> tuple[list[float], list[float]]:
        """(S1, S1_conf) per parameter of the output ``y`` (n,)."""
        s1, conf = self.analyze_many(np.asarray(y, dtype=float)[None, :])
        return s1[0], conf[0]

    def analyze_many(self, ys: np.ndarray) -> tuple[list[list[float]], list[list[float]]]:
        """:meth:`analyze` of every row of ``ys`` (k, n).

        The metrics of one parameter's resamples go through one matrix product, in blocks
        of at most BLOCK_ELEMENTS; the parameters in threads (at most ``threads``).
        """
        ys = np.asarray(ys, dtype=float)
        k, n = ys.shape
        z = norm.ppf(0.5 + self.conf_level / 2.0)
        s1 = np.empty((k, len(self.order)))
        conf = np.empty((k, len(self.order)))

        def parameter(i: int) -> None:
            order, resampled = self.order[i], self.samples[i]
            s1[:, i] = _s1(ys[:, order], self.m, n)
            rows = max(1, BLOCK_ELEMENTS // resampled.size)
            for start in range(0, k, rows):
                block = ys[start:start + rows]
                boot = _s1(block[:, resampled], self.m, self.half)  # (rows, resamples)
                conf[start:start + rows, i] = z * boot.std(axis=-1, ddof=1)

        with ThreadPoolExecutor(max(1, min(self.threads, len(self.order)))) as pool:
            for done in [pool.submit(parameter, i) for i in range(len(self.order))]:
                done.result()  # raises what a parameter raised
        return ([[float(v) for v in row] for row in s1],
                [[float(v) for v in row] for row in conf])
