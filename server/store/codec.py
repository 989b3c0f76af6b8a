"""How a run's series are stored: codec ``f8le-shuffle-zstd`` (and ``-zlib``, read only).

Every array as little-endian float64, concatenated in name order, byte-shuffled (all first
bytes, then all second bytes, ...) and compressed. The shuffle groups the slowly varying sign
and exponent bytes, which halves smooth series; decoding gives the stored floats back bit for
bit. New runs are compressed by Zstandard (``zstandard``, which viser already needs) at its
fast level -1 (:data:`ZSTD_LEVEL`): as small as zlib at level 6 and over ten times faster
both ways. On a full-rate run's shuffled bytes level -1 is 1.8x as fast as level 1 for 0.3 %
more bytes (1.25 against 2.24 ms): the floats' low bytes are noise that no level finds
structure in. The level is not part of the codec: every level decodes the same way, so
runs written at level 1 read as before. Runs stored with zlib (the first codec) are read as
they are.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np
import orjson
import zstandard

from server.store.shuffle import shuffle_bytes, unshuffle_bytes

#: numpy scalars as their values and int keys as strings, as ``json.dumps`` writes them.
_DUMPS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS
#: Zstandard's level for new runs' series (see the module docstring).
ZSTD_LEVEL = -1
#: Encoding of ``series_blob`` for new runs.
SERIES_CODEC = "f8le-shuffle-zstd"
#: Every codec this version reads, and how it decompresses.
_DECOMPRESS = {
    "f8le-shuffle-zstd": lambda blob: zstandard.ZstdDecompressor().decompress(blob),
    "f8le-shuffle-zlib": zlib.decompress,
}


def dumps(value: object) -> str:
    """Compact JSON that refuses NaN and infinities.

    orjson (over ten times faster than the standard library on a run's design block, which
    was a tenth of a POST) writes a non-finite float as ``null``, which would store a value
    that was not there: :func:`check_finite` refuses them first, as ``json.dumps`` with
    ``allow_nan=False`` did.

    Raises:
        ValueError: a float is NaN or infinite.
        TypeError: a value JSON cannot hold.
    """
    check_finite(value)
    return orjson.dumps(value, option=_DUMPS).decode()


def loads(text: str | bytes) -> Any:  # noqa: ANN401 - any JSON value
    """The value of JSON ``text`` (orjson: several times faster than the standard library)."""
    return orjson.loads(text)


def check_finite(value: object) -> None:
    """Raise ValueError if a float anywhere in ``value`` (dicts, lists, tuples) is not finite."""
    stack: list[Any] = [value]
    while stack:
        item = stack.pop()
        kind = type(item)
        if kind is dict:
            stack.extend(item.values())
        elif kind is list or kind is tuple:
            stack.extend(item)
        elif kind is float or isinstance(item, float):
            if item - item != 0.0:  # NaN - NaN and inf - inf are NaN
                raise ValueError(f"out of range float value {item!r} is not JSON compliant")
        elif isinstance(item, dict):
            stack.extend(item.values())
        elif isinstance(item, list | tuple):
            stack.extend(item)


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
    shuffled = shuffle_bytes(flat.view(np.uint8))
    return (dumps(list(series)), dumps([int(a.size) for a in arrays]),
            zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(shuffled))


def decode_series(names_json: str, lengths_json: str, codec: str,
                  blob: bytes) -> Mapping[str, np.ndarray]:
    """Inverse of :func:`encode_series`: name -> read-only float64 array.

    Raises:
        ValueError: unknown codec, or a blob that does not match its names and lengths.
    """
    if codec not in _DECOMPRESS:
        raise ValueError(f"unknown series codec {codec!r}")
    names, lengths = loads(names_json), loads(lengths_json)
    total = sum(lengths)
    try:
        data = _DECOMPRESS[codec](blob)
    except zstandard.ZstdError as exc:
        raise ValueError(f"series blob cannot be decompressed: {exc}") from exc
    if len(names) != len(lengths) or len(data) != 8 * total:
        raise ValueError(f"series blob of {len(data)} bytes does not hold {total} floats")
    flat = unshuffle_bytes(np.frombuffer(data, dtype=np.uint8)).view("<f8").astype(
        np.float64, copy=False)
    flat.setflags(write=False)
    arrays = np.split(flat, np.cumsum(lengths)[:-1]) if names else []
    return MappingProxyType(dict(zip(names, arrays, strict=True)))
