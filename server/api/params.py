"""Path and query parameters the routes share, with their rules (shown in /docs)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Path, Query

from kdmr_core.scenario import RUN_ID_LENGTH, RUN_ID_PATTERN
from server.bodies import OUTPUT_HZ_MAX, OUTPUT_HZ_MIN
from server.schemas import RUN_ID_DESCRIPTION, RUN_ID_EXAMPLE

#: Most runs one listing page holds.
PAGE_LIMIT_MAX = 100

RunIdPath = Annotated[str, Path(
    min_length=RUN_ID_LENGTH, max_length=RUN_ID_LENGTH, pattern=RUN_ID_PATTERN,
    description=RUN_ID_DESCRIPTION, examples=[RUN_ID_EXAMPLE])]

OutputHzQuery = Annotated[float | None, Query(
    ge=OUTPUT_HZ_MIN, le=OUTPUT_HZ_MAX, allow_inf_nan=False,
    description=f"most samples per second of the JSON series [Hz], in [{OUTPUT_HZ_MIN:g}, "
                f"{OUTPUT_HZ_MAX:g}]:"
                " every k-th sample is kept, k the smallest stride with 1 / (k dt_s) <= "
                "output_hz (samples, not averages); leave out for the full rate. The metrics "
                "and the CSV always use the full rate.",
    examples=[100.0])]

LimitQuery = Annotated[int, Query(
    ge=1, le=PAGE_LIMIT_MAX, description=f"runs per page, 1 to {PAGE_LIMIT_MAX}")]

BeforeQuery = Annotated[str | None, Query(
    min_length=RUN_ID_LENGTH, max_length=RUN_ID_LENGTH, pattern=RUN_ID_PATTERN,
    description="cursor: list the runs stored before this run id (the previous page's "
                "next_before); leave out for the newest",
    examples=[RUN_ID_EXAMPLE])]

FormatQuery = Annotated[Literal["json", "npz"], Query(
    description="json: the body as JSON; npz: a NumPy archive of the series (float64, one "
                "array per series name) with the rest of the body as JSON in its `run` entry "
                "(numpy.load reads it; see README)")]
