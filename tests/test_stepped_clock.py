"""The stepped clock (tests/support/clock.py): simulated seconds, threads taking turns."""

from __future__ import annotations

import threading

import pytest

from tests.support.clock import SteppedClock


def test_sleep_lets_simulated_seconds_pass_at_once() -> None:
    clock = SteppedClock(10.0)
    clock.sleep(2.5)
    clock.sleep(-1.0)  # a late deadline: no time passes
    assert clock.now() == 12.5


def _ticker(clock: SteppedClock, period_s: float, name: str, log: list[tuple[float, str]],
            stop: threading.Event) -> threading.Thread:
    def run() -> None:
        while not stop.is_set():
            log.append((clock.now(), name))
            clock.sleep(period_s)
    return threading.Thread(target=run)


def test_threads_take_turns_in_time_order_the_same_every_time() -> None:
    runs = []
    for _ in range(5):
        log: list[tuple[float, str]] = []
        stop = threading.Event()
        with SteppedClock() as clock:
            thread = _ticker(clock, 0.02, "stream", log, stop)
            thread.start()
            for _ in range(10):
                log.append((clock.now(), "loop"))
                clock.sleep(0.005)
            stop.set()
            thread.join()
        runs.append(log)
    assert all(r == runs[0] for r in runs)
    times = [t for t, _ in runs[0]]
    assert times == sorted(times)
    assert [t for t, n in runs[0] if n == "stream"] == pytest.approx([0.0, 0.02, 0.04])


def test_joining_a_sleeping_thread_lets_its_time_pass() -> None:
    log: list[tuple[float, str]] = []
    stop = threading.Event()
    with SteppedClock() as clock:
        thread = _ticker(clock, 1.0, "slow", log, stop)
        thread.start()
        clock.sleep(0.0)  # the ticker has slept once: it is on the clock
        stop.set()
        thread.join(timeout=60.0)  # wakes it at 1.0 s (not after 60 s of wall clock)
        assert not thread.is_alive() and clock.now() == 1.0


def test_a_thread_dying_of_an_error_does_not_hold_the_others(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(threading, "excepthook", lambda args: None)  # quiet: the error is meant
    with SteppedClock() as clock:
        def fail() -> None:
            clock.sleep(0.1)
            raise RuntimeError("a bug in a thread")
        thread = threading.Thread(target=fail)
        thread.start()
        clock.sleep(0.0)
        clock.sleep(1.0)  # wakes it at 0.1, it dies; then time goes on to 1.0
        thread.join()
    assert clock.now() == 1.0
