"""The admission gate with real threads: N run, M wait, the rest are refused at once."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

from server.admission import Admission, ServerBusyError, cores


def wait_until(condition: Callable[[], bool], timeout_s: float = 30.0) -> None:
    """Block until ``condition()`` holds (a safety deadline, not a timing assertion)."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "condition never held"
        time.sleep(0.005)


class Holder:
    """A thread that takes a slot and keeps it until released."""

    def __init__(self, gate: Admission, bounded: bool = True) -> None:
        self.release = threading.Event()
        self.entered = threading.Event()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, args=(gate, bounded))
        self.thread.start()

    def _run(self, gate: Admission, bounded: bool) -> None:
        try:
            with gate.slot(bounded):
                self.entered.set()
                self.release.wait()
        except BaseException as exc:  # noqa: BLE001 - checked by the test
            self.error = exc

    def finish(self) -> None:
        self.release.set()
        self.thread.join()


def test_saturated_gate_refuses_at_once_and_recovers() -> None:
    gate = Admission(max_running=1, max_queued=1, retry_after_s=3)
    first = Holder(gate)
    first.entered.wait()
    second = Holder(gate)  # waits for the slot
    wait_until(lambda: gate.load().queued == 1)
    assert gate.load().running == 1
    with pytest.raises(ServerBusyError, match="busy") as info:
        with gate.slot():
            pass
    assert info.value.retry_after_s == 3
    first.finish()
    second.entered.wait()  # the queued one got the slot
    assert gate.load().running == 1 and gate.load().queued == 0
    second.finish()
    with gate.slot():  # recovered
        assert gate.load().running == 1
    assert gate.load().running == 0
    assert first.error is None and second.error is None


def test_unbounded_callers_wait_and_are_not_refused() -> None:
    """A dashboard session waits for a slot; it neither is refused nor takes a queue place."""
    gate = Admission(max_running=1, max_queued=0)
    rest = Holder(gate)
    rest.entered.wait()
    dashboard = Holder(gate, bounded=False)
    wait_until(lambda: gate.load().queued == 1)
    with pytest.raises(ServerBusyError):  # REST: the one slot is taken, no queue
        with gate.slot():
            pass
    rest.finish()
    dashboard.entered.wait()
    dashboard.finish()
    assert dashboard.error is None


def test_a_queued_request_gives_up_after_max_wait() -> None:
    gate = Admission(max_running=1, max_queued=1, max_wait_s=0.05)
    holder = Holder(gate)
    holder.entered.wait()
    with pytest.raises(ServerBusyError, match="within"):
        with gate.slot():
            pass
    holder.finish()
    assert gate.load().queued == 0


def test_slot_is_released_when_the_work_fails() -> None:
    gate = Admission(max_running=1, max_queued=0)
    with pytest.raises(ZeroDivisionError):
        with gate.slot():
            _ = 1 / 0
    with gate.slot():
        pass
    assert gate.load().running == 0


def test_bad_sizes_are_refused_and_cores_is_positive() -> None:
    with pytest.raises(ValueError):
        Admission(0, 1)
    with pytest.raises(ValueError):
        Admission(1, -1)
    assert cores() >= 1
