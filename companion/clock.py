"""The companion's clock: monotonic seconds and a way to wait.

One clock is shared by the runtime, the vehicle links and the camera sources: their timestamps
are its readings, and their timed pauses are its :meth:`Clock.sleep`. The wall clock in
flight; a stepped clock in tests.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Monotonic seconds and a way to wait."""

    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class WallClock:
    """``time.monotonic`` and ``time.sleep``."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        time.sleep(max(0.0, seconds))
