"""Read-only arrays: the core's results are immutable (STYLE.md)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def frozen(values: npt.ArrayLike, dtype: type | None = None) -> np.ndarray:
    """``values`` as a contiguous, read-only array of floats (complex if they are complex).

    A read-only contiguous array of that type is returned as it is; anything else is copied,
    so a caller's own array is never frozen under it.
    """
    kind = dtype or (complex if np.iscomplexobj(values) else float)
    if (isinstance(values, np.ndarray) and not values.flags.writeable
            and values.flags.c_contiguous and values.dtype == np.dtype(kind)):
        return values
    array: np.ndarray = np.array(values, dtype=kind, order="C")
    array.setflags(write=False)
    return array
