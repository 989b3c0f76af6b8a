"""SALib's RBD-FAST first-order indices, batched: the same numbers, ~20x sooner.

:func:`SALib.analyze.rbd_fast.analyze` estimates S1 and its bootstrap confidence with one
periodogram per parameter and per resample (100 by default): ~70 ms per metric on 1,000
members, 43 metrics on a robustness study, ~3 s of a study's wall time. Here the resamples
of one parameter go through one periodogram of a 2-D array (scipy's ``periodogram`` along the
last axis computes each row exactly as it computes a 1-D series), the resampling draws are
the same calls of the same generator in the same order, and the sort orders of the inputs
(which depend on x alone) are computed once for every metric of a study. The indices equal
SALib's exactly (``tests/test_rbd_fast.py`` holds them together); SALib stays the definition.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import periodogram
from scipy.stats import norm

#: SALib's defaults: harmonics summed (the interference factor), bootstrap resamples, level.
HARMONICS, RESAMPLES, CONF_LEVEL = 10, 100, 0.95


def _order(x: np.ndarray) -> np.ndarray:
    """SALib's permute_outputs order of the samples, along the last axis."""
    idx = np.argsort(x, axis=-1)
    return np.concatenate([idx[..., ::2], idx[..., 1::2][..., ::-1]], axis=-1)


def _s1(permuted: np.ndarray, m: int, n: int) -> np.ndarray:
    """compute_first_order then unskew_S1 of SALib, along the last axis."""
    _, pxx = periodogram(permuted, axis=-1)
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
        y = np.asarray(y, dtype=float)
        n = y.size
        s1, conf = [], []
        z = norm.ppf(0.5 + self.conf_level / 2.0)
        for order, (idx, resampled) in zip(self.order, self.samples, strict=True):
            s1.append(float(_s1(y[order], self.m, n)))
            conf.append(float(z * _s1(y[resampled], self.m, idx.shape[1]).std(ddof=1)))
        return s1, conf
