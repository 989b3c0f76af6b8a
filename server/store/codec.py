"""How a run's series are stored: codec ``f8le-shuffle-zlib``.

Every array as little-endian float64, concatenated in name order, byte-shuffled (all first
bytes, then all second bytes, ...) and zlib-compressed. The shuffle groups the slowly varying
sign and exponent bytes, which makes smooth series about 30 % smaller than zlib alone;
decoding gives the stored floats back bit for bit.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

#: Encoding of ``series_blob``.
SERIES_CODEC = "f8le-shuffle-zlib"


def dumps(value: object) -> str:
    """Compact JSON that refuses NaN and infinities."""
    return json.dumps(value, allow_nan=False, separators=(",", ":"))


def encode_series(series: Mapping[str, np.ndarray]) -> tuple[str, str, bytes]:
    """Names (JSON), lengths (JSON) and the compressed blob of ``series``.

    Raises:
        ValueError: a series is not one-dimensional.
    """
    arrays = []
    for name, values in series.items():
        array = np.asarray(values, dtype="<f8")
        if array.ndim != 1:
            raise ValueError(f"series {name!r}: must be one-dimensional, got shape "
                             f"{array.shape}")
        arrays.append(array)
    flat = np.concatenate(arrays) if arrays else np.empty(0, dtype="<f8")
    shuffled = flat.view(np.uint8).reshape(-1, 8).T.tobytes()
    return (dumps(list(series)), dumps([int(a.size) for a in arrays]),
            zlib.compress(shuffled, 6))


def decode_series(names_json: str, lengths_json: str, codec: str,
                  blob: bytes) -> Mapping[str, np.ndarray]:
    """Inverse of :func:`encode_series`: name -> read-only float64 array.

    Raises:
        ValueError: unknown codec, or a blob that does not match its names and lengths.
    """
    if codec != SERIES_CODEC:
        raise ValueError(f"unknown series codec {codec!r}")
    names, lengths = json.loads(names_json), json.loads(lengths_json)
    total = sum(lengths)
    data = zlib.decompress(blob)
    if len(names) != len(lengths) or len(data) != 8 * total:
        raise ValueError(f"series blob of {len(data)} bytes does not hold {total} floats")
    shuffled = np.frombuffer(data, dtype=np.uint8).reshape(8, total)
    flat = shuffled.T.copy().view("<f8").reshape(total).astype(np.float64, copy=False)
    flat.setflags(write=False)
    arrays = np.split(flat, np.cumsum(lengths)[:-1]) if names else []
    return MappingProxyType(dict(zip(names, arrays, strict=True)))
