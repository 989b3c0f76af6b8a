"""The Python client (kdmr_client) against the app: its series equal the CSV export, its
designs the REST bodies, and a refusal names the field."""

from __future__ import annotations

import csv
import io
import itertools

import httpx
import numpy as np
import pytest

from kdmr_client import ApiError, Client

SHORT = {"duration_s": 0.6, "pitch": {"v_des": [[0.1, 0.7]]}}


@pytest.fixture()
def kdmr(api: httpx.Client) -> Client:
    return Client(http=api)


def test_series_equal_the_csv_export_bit_for_bit(kdmr: Client) -> None:
    run = kdmr.run(SHORT, roll={"v_des": [[0.2, -0.4]]})
    rows = list(csv.reader(io.StringIO(kdmr.series_csv(run.id))))
    assert rows[0] == list(run.series)
    table = np.array(rows[1:], dtype=float)
    for i, name in enumerate(rows[0]):
        assert run.series[name].dtype == np.float64
        assert np.array_equal(run.series[name].view(np.uint64), table[:, i].view(np.uint64))


def test_run_get_and_list_agree_with_rest(kdmr: Client, api: httpx.Client) -> None:
    run = kdmr.run(preset="paper-fig5-right", duration_s=0.5)
    rest = api.get(f"/api/v1/runs/{run.id}").json()
    assert run.metric("roll.peak_accel_g") == rest["metrics"]["roll"]["peak_accel_g"]
    assert run.metric("arm.status") == rest["metrics"]["arm"]["status"]
    assert run.share_url == rest["share_url"]
    again = kdmr.get(run.id, output_hz=100)
    assert again.series_stride == 10 and len(again.series["t_s"]) == len(
        rest["series"]["t_s"][::10])
    assert run.id in [r.id for r in itertools.islice(kdmr.list(limit=2), 50)]
    with pytest.raises(KeyError):
        run.metric("roll.nope")


def test_designs_equal_the_rest_body(kdmr: Client, api: httpx.Client) -> None:
    design = kdmr.lqr("roll", preset="relaxed-zmp")
    assert design.model_dump(mode="json") == api.post(
        "/api/v1/lqr", json={"axis": "roll", "preset": "relaxed-zmp"}).json()


def test_a_refusal_raises_with_the_fields_named(kdmr: Client) -> None:
    with pytest.raises(ApiError) as info:
        kdmr.run(pitch={"R": [[1, 0], [0, -1]]})
    assert info.value.status == 422 and info.value.fields == ["pitch.R"]
    assert "pitch.R" in str(info.value)


def test_bryson_and_gains_equal_the_rest_answers(kdmr: Client, api: httpx.Client) -> None:
    from kdmr_client.client import GAINS_SUFFIXES
    from server.gains_export import EXPORT_FORMATS

    limits = {"v_error_max_mps": 0.5, "phi_max_rad": 0.2, "f_max_n": 150.0, "tau_max_nm": 2.0}
    assert kdmr.bryson("roll", **limits).model_dump(mode="json") == api.post(
        "/api/v1/lqr/bryson", json={"axis": "roll", **limits}).json()
    assert GAINS_SUFFIXES == {name: f.suffix for name, f in EXPORT_FORMATS.items()}
    run = kdmr.run(SHORT)
    for fmt, suffix in GAINS_SUFFIXES.items():
        assert kdmr.gains(run.id, fmt) == api.get(f"/api/v1/runs/{run.id}/gains{suffix}").text
    with pytest.raises(ValueError, match="fmt"):
        kdmr.gains(run.id, "pdf")
