"""The service on a real store: stored and unstored paths agree; output_hz strides."""

from __future__ import annotations

import json
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from kdmr_core import limits
from kdmr_core.errors import ParameterError
from kdmr_core.scenario import ScenarioIn
from server.bodies import OUTPUT_HZ_MAX, OUTPUT_HZ_MIN, decimation_stride
from server.service import TunerService
from server.store import RunNotFoundError, RunStore


def test_stored_run_is_the_computed_run(tmp_path: Path) -> None:
    """``run`` (nothing stored, as a dashboard may call it) and ``create_run`` (stored, as the
    REST route calls it) give the same id, scenario, designs, metrics and series."""
    store = RunStore(tmp_path / "runs.sqlite3")
    try:
        service = TunerService(store, "http://example.org/")
        request = ScenarioIn(preset="paper-fig5-right", duration_s=2.0)
        fields = ("id", "model_version", "scenario", "lqr", "metrics", "series")
        unstored = service.result_body(*service.run(request)).model_dump(mode="json",
                                                                          include=set(fields))
        stored = service.run_body(request).model_dump(mode="json")
        assert stored["share_url"] == f"http://example.org/r/{stored['id']}"
        # as a client sees them (the unstored metrics hold tuples where JSON has lists)
        assert json.dumps({k: stored[k] for k in unstored}) == json.dumps(unstored)
        assert service.get_body(stored["id"]).model_dump(mode="json") == stored
        with pytest.raises(RunNotFoundError, match="aaaaaaaaaaaaaaaa"):
            service.get_body("aaaaaaaaaaaaaaaa")
    finally:
        store.close()


@given(st.floats(limits.DT_MIN_S, limits.DT_MAX_S),
       st.floats(OUTPUT_HZ_MIN, OUTPUT_HZ_MAX))
def test_stride_is_the_smallest_within_the_rate(dt_s: float, output_hz: float) -> None:
    k = decimation_stride(dt_s, output_hz)
    assert k >= 1
    assert 1.0 / (k * dt_s) <= output_hz * (1 + 1e-9)
    if k > 1:
        assert 1.0 / ((k - 1) * dt_s) > output_hz * (1 - 1e-9)


def test_exact_ratios_and_full_rate() -> None:
    assert decimation_stride(1e-3, 100.0) == 10
    assert decimation_stride(1e-3, 1000.0) == 1
    assert decimation_stride(1e-3, None) == 1
    assert decimation_stride(1e-4, OUTPUT_HZ_MIN) == 10_000_000


@pytest.mark.parametrize("hz", [0.0, -1.0, 5e-324, float("nan"), float("inf"), 1e5])
def test_rates_outside_the_bounds_name_the_field(hz: float) -> None:
    with pytest.raises(ParameterError, match="output_hz") as info:
        decimation_stride(1e-3, hz)
    assert info.value.field == "output_hz"


def test_a_new_run_posted_at_once_by_several_clients_is_stored_once(tmp_path: Path) -> None:
    """Four threads post the same new scenario at the same moment: each simulates it, one
    stores it (created), and the others answer with that stored run as stored (not created,
    its ``created_at``), as a later POST of it would."""
    store = RunStore(tmp_path / "runs.sqlite3")
    try:
        service = TunerService(store, "http://example.org/")
        request = ScenarioIn(duration_s=0.5)
        start = threading.Barrier(4)

        def post(_: int) -> tuple[dict, bool]:
            start.wait()
            body, created = service.post_body(request)
            return body.model_dump(mode="json"), created

        with ThreadPoolExecutor(4) as pool:
            answers = list(pool.map(post, range(4)))
        assert sorted(created for _, created in answers) == [False, False, False, True]
        stored = service.get_body(answers[0][0]["id"]).model_dump(mode="json")
        for body, _ in answers:
            assert body == stored
    finally:
        store.close()
