"""A run's result and its errors cross process boundaries intact (pickle, worker processes).

A run in a worker process (``benchmarks/bench_pool.py``'s pool, a Dask worker) comes back
pickled. These tests check that nothing is lost or changed on the way (every series bit for
bit, every metric, the gains), through pickle itself and through a real worker process of a
``ProcessPoolExecutor``, and that the errors a run raises there arrive as the same error class
naming the same field and rule (the REST 422 is built from them).
"""

from __future__ import annotations

import os
import pickle
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np
import pytest

from kdmr_core.errors import NumericalError, ParameterError
from kdmr_core.registry import MetricValues
from kdmr_core.run import RunResult, result_metrics, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve


def assert_same_result(got: RunResult, want: RunResult) -> None:
    """Every series bit for bit, the metrics and the gains equal, the scenario the same."""
    assert got.scenario == want.scenario
    got_series, want_series = got.series(), want.series()
    assert list(got_series) == list(want_series)
    for name, values in want_series.items():
        assert np.array_equal(got_series[name], values, equal_nan=True), name
    assert result_metrics(got) == result_metrics(want)
    for axis in ("pitch", "roll"):
        assert np.array_equal(got.axis(axis).design.K, want.axis(axis).design.K)


def short(**fields: object) -> ScenarioIn:
    """A 1 s run (1,000 steps): every series and metric, quickly."""
    return ScenarioIn.model_validate({"duration_s": 1.0, **fields})


def test_a_result_survives_pickle() -> None:
    """pickle round trip of a run's result: equal to the original in every part."""
    result = run_scenario(resolve(short()))
    assert_same_result(pickle.loads(pickle.dumps(result, pickle.HIGHEST_PROTOCOL)), result)


def test_metric_values_pickle_by_their_values() -> None:
    """A MetricValues comes back as one, with the same items and attribute access."""
    values = MetricValues({"settling_time_s": 1.25, "tipover": False})
    back = pickle.loads(pickle.dumps(values))
    assert isinstance(back, MetricValues)
    assert dict(back) == {"settling_time_s": 1.25, "tipover": False}
    assert back.settling_time_s == 1.25


@pytest.mark.parametrize("cls", [ParameterError, NumericalError])
def test_parameter_errors_pickle_with_field_and_rule(cls: type[ParameterError]) -> None:
    """The class, the field, the rule and the message survive (the REST 422 names them)."""
    error = cls("pitch.R", "must be symmetric positive definite")
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is cls
    assert (back.field, back.rule) == ("pitch.R", "must be symmetric positive definite")
    assert str(back) == "pitch.R: must be symmetric positive definite"


@pytest.fixture(scope="module")
def worker() -> Iterator[ProcessPoolExecutor]:
    """One worker process (forkserver: a fresh interpreter, never a fork of this one)."""
    with ProcessPoolExecutor(1, mp_context=get_context("forkserver")) as pool:
        yield pool


def test_the_worker_is_another_process(worker: ProcessPoolExecutor) -> None:
    """The hop is real: the worker's process id is not this one's."""
    assert worker.submit(os.getpid).result() != os.getpid()


def test_a_worker_run_equals_the_run_in_this_process(worker: ProcessPoolExecutor) -> None:
    """The same scenario there and here: the same result, bit for bit."""
    scenario = resolve(short(pitch={"v_des": [[0.2, 1.5]]}, roll={"v_des": [[0.3, -0.5]]}))
    assert_same_result(worker.submit(run_scenario, scenario).result(),
                       run_scenario(scenario))


def test_an_unstabilizable_design_is_the_same_error_from_a_worker(
        worker: ProcessPoolExecutor) -> None:
    """Weights 24 decades apart: the Riccati solver fails (NumericalError naming pitch.R, as
    tests/test_robustness.py shows for the design alone), the same way there as here."""
    scenario = resolve(short(pitch={"R": [[1e-12, 0.0], [0.0, 1e-12]],
                                    "Q": [[1e12, 0, 0], [0, 1e12, 0], [0, 0, 1e12]]}))
    with pytest.raises(NumericalError) as here:
        run_scenario(scenario)
    assert here.value.field == "pitch.R"
    with pytest.raises(NumericalError) as there:
        worker.submit(run_scenario, scenario).result()
    assert type(there.value) is type(here.value)
    assert (there.value.field, there.value.rule) == (here.value.field, here.value.rule)
