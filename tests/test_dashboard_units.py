"""Pieces of the dashboard that need no browser: slider mapping, latest-wins, decimation."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from web.controls import (
    command_from_sliders,
    log_slider_value,
    sliders_from_command,
    weight_from_slider,
)
from web.plots import display_indices
from web.scene import AMBER, GREEN, RED, margin_color
from web.worker import LatestWins


def test_log_sliders_round_trip_and_zero_at_the_left_end() -> None:
    for w in (1e-5, 3e-5, 1.0, 100.0):
        assert weight_from_slider(log_slider_value(w, -8, 4), -8, False) == pytest.approx(w)
    assert log_slider_value(0.0, -6, 6) == -6
    assert weight_from_slider(-6, -6, zero_at_low=True) == 0.0
    assert weight_from_slider(-6, -6, zero_at_low=False) == pytest.approx(1e-6)


def test_command_sliders_round_trip() -> None:
    assert command_from_sliders(3.6, 1.0, 4.0, 8.0) == [[1.0, 3.6], [4.0, 0.0]]
    assert command_from_sliders(3.5, 1.0, 6.0, 6.0) == [[1.0, 3.5]]  # stop at the end: none
    assert command_from_sliders(0.0, 1.0, 4.0, 8.0) == []
    assert sliders_from_command([[1.0, 3.6], [4.0, 0.0]], 8.0) == (3.6, 1.0, 4.0)
    assert sliders_from_command([], 6.0) == (0.0, 1.0, 6.0)
    assert sliders_from_command([[1, 1], [2, 2], [3, 0]], 6.0) is None  # not a step-and-stop


def test_latest_wins_runs_the_newest_and_drops_the_rest() -> None:
    gate = threading.Event()
    seen: list[int] = []

    def handle(item: int) -> None:
        if item == 0:
            gate.wait(5)  # hold the worker busy while newer requests pile up
        seen.append(item)

    worker: LatestWins[int] = LatestWins(handle)
    worker.submit(0)
    time.sleep(0.05)
    for i in range(1, 20):
        worker.submit(i)
    gate.set()
    deadline = time.monotonic() + 5
    while not worker.idle and time.monotonic() < deadline:
        time.sleep(0.01)
    worker.stop()
    assert seen == [0, 19]
    assert worker.dropped == 18


def test_latest_wins_survives_a_failing_request() -> None:
    seen: list[int] = []

    def handle(item: int) -> None:
        if item == 1:
            raise RuntimeError("boom")
        seen.append(item)

    worker: LatestWins[int] = LatestWins(handle)
    worker.submit(1)
    time.sleep(0.05)
    worker.submit(2)
    deadline = time.monotonic() + 5
    while seen != [2] and time.monotonic() < deadline:
        time.sleep(0.01)
    worker.stop()
    assert seen == [2]


def test_decimation_keeps_every_extreme() -> None:
    n = 6001
    y = np.zeros(n)
    y[1001] = -0.7  # a one-sample jolt, like Model 1's at the step
    z = np.sin(np.linspace(0, 20, n))
    idx = display_indices(n, [y, z], max_points=500)
    assert len(idx) < 600
    assert 1001 in idx and idx[0] == 0 and idx[-1] == n - 1
    assert z[idx].max() == z.max() and z[idx].min() == z.min()


def test_margin_colours() -> None:
    assert margin_color(0.2) == GREEN
    assert margin_color(0.8) == AMBER
    assert margin_color(1.0) == RED
