"""The byte shuffle of the series codec, compiled: float64 bytes grouped by position.

``shuffle_bytes`` turns n float64 values (8n bytes, value by value) into eight planes of n
bytes (every value's first byte, then every second byte, ...); ``unshuffle_bytes`` is its
inverse. numpy's strided transpose copy did the same about four times slower, and holding
the GIL; these loops release it (``nogil``), so a run's store write can proceed while
another thread encodes its response.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _shuffle(src, out):  # noqa: ANN001, ANN202
    n = src.shape[0] // 8
    for i in range(n):
        for b in range(8):
            out[b * n + i] = src[i * 8 + b]


@njit(cache=True, nogil=True)
def _unshuffle(src, out):  # noqa: ANN001, ANN202
    n = src.shape[0] // 8
    for i in range(n):
        for b in range(8):
            out[i * 8 + b] = src[b * n + i]


def shuffle_bytes(values: np.ndarray) -> bytes:
    """The eight byte planes of ``values``: uint8, contiguous, a whole number of float64s."""
    out = np.empty_like(values)
    _shuffle(_checked(values), out)
    return out.tobytes()


def unshuffle_bytes(planes: np.ndarray) -> np.ndarray:
    """The float64 bytes (uint8, value by value) of eight byte planes: a new writable array."""
    out = np.empty(planes.shape[0], dtype=np.uint8)
    _unshuffle(_checked(planes), out)
    return out


def _checked(data: np.ndarray) -> np.ndarray:
    if data.dtype != np.uint8 or data.ndim != 1 or data.shape[0] % 8:
        raise ValueError(f"expected whole float64s as bytes, got {data.dtype} {data.shape}")
    return np.ascontiguousarray(data)
