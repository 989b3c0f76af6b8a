"""output_hz: the stride keeps the rate at or below the request, and is the smallest that does."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from kdmr_core import limits
from kdmr_core.errors import ParameterError
from server.service import OUTPUT_HZ_MAX, OUTPUT_HZ_MIN, decimation_stride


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
