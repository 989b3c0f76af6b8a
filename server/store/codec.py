"""How a run's series are stored: codec ``f8le-shuffle-zstd`` (and ``-zlib``, read only).

Every array as little-endian float64, concatenated in name order, byte-shuffled (all first
bytes, then all second bytes, ...) and compressed. The shuffle groups the slowly varying sign
and exponent bytes, which halves smooth series; decoding gives the stored floats back bit for
bit. New runs are compressed by Zstandard at level 1 (``zstandard``, which viser already
needs): as small as zlib at level 6 and over ten times faster both ways, which is most of a
POST's store write. Runs stored with zlib (the first codec) are read as they are.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
import zstandard

#: Encoding of ``series_blob`` for new runs.
SERIES_CODEC = "f8le-shuffle-zstd"
#: Every codec this version reads, and how it decompresses.
_DECOMPRESS = {
    "f8le-shuffle-zstd": lambda blob: zstandard.ZstdDecompressor().decompress(blob),
    "f8le-shuffle-zlib": zlib.decompress,
}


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
            zstandard.ZstdCompressor(level=1).compress(shuffled))


def decode_series(names_json: str, lengths_json: str, codec: str,
                  blob: bytes) -> Mapping[str, np.ndarray]:
    """Inverse of :func:`encode_series`: name -> read-only float64 array.

    Raises:
        ValueError: unknown codec, or a blob that does not match its names and lengths.
    """
    if codec not in _DECOMPRESS:
        raise ValueError(f"unknown series codec {codec!r}")
    names, lengths = json.loads(names_json), json.loads(lengths_json)
    total = sum(lengths)
    try:
        data = _DECOMPRESS[codec](blob)
    except zstandard.ZstdError as exc:
        raise ValueError(f"series blob cannot be decompressed: {exc}") from exc
    if len(names) != len(lengths) or len(data) != 8 * total:
        raise ValueError(f"series blob of {len(data)} bytes does not hold {total} floats")
    shuffled = np.frombuffer(data, dtype=np.uint8).reshape(8, total)
    flat = shuffled.T.copy().view("<f8").reshape(total).astype(np.float64, copy=False)
    flat.setflags(write=False)
    arrays = np.split(flat, np.cumsum(lengths)[:-1]) if names else []
    return MappingProxyType(dict(zip(names, arrays, strict=True)))
