"""A clock for tests about logic, not timing: simulated seconds, no wall clock."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Callable
from types import TracebackType
from typing import Any


class SteppedClock:
    """``now()`` returns simulated seconds; ``sleep(s)`` lets ``s`` of them pass at once.

    Threads that share the clock (the runtime's setpoint streamer beside its mission loop) take
    turns: time moves only when none of them runs, to the earliest wake-up, waking that thread
    alone; so a run is the same every time, whatever the scheduler does. A thread shares the
    clock once it sleeps on it; a ``with clock:`` block shares it with the thread that enters
    the block (until it leaves) and with every thread started inside it (until it ends).
    Inside the block a thread blocked in ``Thread.join`` does not count as running (the thread
    it waits for may need time to pass, as on the wall clock). Every thread started inside the
    block must sleep on the clock, end, or be joined.
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self._now = start_s
        self._cond = threading.Condition()
        self._members: list[threading.Thread] = []  # the threads sharing the clock
        self._asleep: dict[threading.Thread, tuple[float, int]] = {}  # -> (wake-up, order)
        self._joining: set[threading.Thread] = set()
        self._order = itertools.count()
        self._restore: list[tuple[Any, str, Any]] = []

    def now(self) -> float:
        return self._now

    def sleep(self, seconds: float) -> None:
        me = threading.current_thread()
        with self._cond:
            if me not in self._members:
                self._members.append(me)
            self._asleep[me] = (self._now + max(0.0, seconds), next(self._order))
            self._wake_next()
            self._cond.wait_for(lambda: me not in self._asleep)

    def _wake_next(self) -> None:
        """With the lock held: once no member runs, move time on to the earliest wake-up."""
        if not self._asleep or any(t not in self._asleep and t not in self._joining
                                   for t in self._members):
            return
        first = min(self._asleep, key=self._asleep.__getitem__)
        wake_s, _ = self._asleep.pop(first)
        self._now = max(self._now, wake_s)
        self._cond.notify_all()

    def _leave(self, thread: threading.Thread) -> None:
        with self._cond:
            if thread in self._members:
                self._members.remove(thread)
            self._wake_next()

    def __enter__(self) -> SteppedClock:
        start, join = threading.Thread.start, threading.Thread.join

        def clocked_start(thread: threading.Thread) -> None:
            run: Callable[[], None] = thread.run

            def clocked_run() -> None:
                try:
                    run()
                finally:
                    self._leave(thread)

            thread.run = clocked_run  # type: ignore[method-assign]
            with self._cond:
                self._members.append(thread)
            start(thread)

        def clocked_join(thread: threading.Thread, timeout: float | None = None) -> None:
            me = threading.current_thread()
            with self._cond:
                self._joining.add(me)
                self._wake_next()
            try:
                join(thread, timeout)
            finally:
                with self._cond:
                    self._joining.discard(me)

        with self._cond:
            if threading.current_thread() not in self._members:
                self._members.append(threading.current_thread())
        self._restore = [(threading.Thread, "start", start), (threading.Thread, "join", join)]
        threading.Thread.start = clocked_start  # type: ignore[method-assign, assignment]
        threading.Thread.join = clocked_join  # type: ignore[method-assign, assignment]
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 tb: TracebackType | None) -> None:
        for owner, name, original in self._restore:
            setattr(owner, name, original)
        self._restore = []
        self._leave(threading.current_thread())
