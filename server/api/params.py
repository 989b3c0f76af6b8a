"""Path and query parameters the routes share, with their rules (shown in /docs)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Path, Query
from pydantic import AfterValidator

from kdmr_core.scenario import RUN_ID_LENGTH, RUN_ID_PATTERN, PresetName
from server.bodies import OUTPUT_HZ_MAX, OUTPUT_HZ_MIN
from server.schemas import RUN_ID_DESCRIPTION, RUN_ID_EXAMPLE, RUN_TAGS_MAX, Tag
from server.store import check_sort, sort_keys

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
    description="cursor: list the runs after this run id in the same listing (the previous "
                "page's next_before, with the same filters and sort); leave out for the first "
                "page",
    examples=[RUN_ID_EXAMPLE])]

FormatQuery = Annotated[Literal["json", "npz"], Query(
    description="json: the body as JSON; npz: a NumPy archive of the series (float64, one "
                "array per series name) with the rest of the body as JSON in its `run` entry "
                "(numpy.load reads it; see README)")]

TagQuery = Annotated[list[Tag] | None, Query(
    max_length=RUN_TAGS_MAX,
    description="only runs carrying this tag (exact, case-sensitive); repeat it "
                "(`tag=a&tag=b`) for runs that carry every one of them",
    examples=[["floor-test"]])]

PresetQuery = Annotated[PresetName | None, Query(
    description="only runs whose scenario started from this preset (GET /api/v1/presets)",
    examples=["paper-fig5-left"])]

TextQuery = Annotated[str | None, Query(
    min_length=1, max_length=200,
    description="only runs whose name or notes contain this text, regardless of case",
    examples=["launch"])]

SortQuery = Annotated[str, Query(
    max_length=100, json_schema_extra={"enum": list(sort_keys())},
    description="order of the listing: `created_at` (oldest first), `-created_at` (newest "
                "first, the default) or any scalar metric's dotted name (as in a run's "
                "metrics.csv, e.g. `pitch.settling_time_s`), ascending, or descending with a "
                "leading `-` (`-arm.voltage_peak_v`); runs without the metric come last, "
                "ties newest first",
    examples=["pitch.settling_time_s"]), AfterValidator(check_sort)]
