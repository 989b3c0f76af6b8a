"""Read-only arrays: the core's results are immutable (STYLE.md)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def frozen(values: npt.ArrayLike) -> np.ndarray:
    """``values`` as a contiguous, read-only float (or complex) array.

    A contiguous float array is frozen in place, without a copy.
    """
    dtype = complex if np.iscomplexobj(values) else float
    array = np.ascontiguousarray(values, dtype=dtype)
    array.setflags(write=False)
    return array
