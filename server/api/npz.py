"""A run as a NumPy ``.npz`` archive: its series as float64 arrays, the rest as JSON.

``numpy.load`` opens it straight into arrays (and ``pandas.DataFrame`` takes them); the
archive holds one array per series, under the series' name, and ``run``: a 0-d string array
holding the run's JSON body without the series::

    archive = numpy.load(io.BytesIO(response.content))
    v = archive["pitch.v_mps"]; body = json.loads(archive["run"].item())
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import orjson

from server.schemas import RunResponse

MEDIA_TYPE = "application/x-npz"
#: The archive entry holding the body without its series.
BODY_ENTRY = "run"


def run_npz(body: RunResponse) -> bytes:
    """The archive of ``body`` (uncompressed: the series are read back as fast as possible)."""
    rest = body.model_dump(mode="json", exclude={"series"})
    entries: dict[str, Any] = {name: np.asarray(values, dtype=np.float64)
                               for name, values in body.series.items()}
    entries[BODY_ENTRY] = np.array(orjson.dumps(rest).decode())
    buffer = io.BytesIO()
    np.savez(buffer, **entries)
    return buffer.getvalue()
