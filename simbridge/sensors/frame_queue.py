"""Camera frames in time: a capture every ``period``, each handed out ``latency`` after its
capture, oldest first. The lockstep runner and the real-time loop count time in physics steps
(whole numbers: exact), the camera bridge in seconds of its local clock. Delivered frames go
to a :data:`FrameSink`."""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Sequence
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

log = logging.getLogger(__name__)

T = TypeVar("T")
FrameSink = Callable[[NDArray[np.uint8], float], None]  # where frames go: (frame, capture time)


class FrameQueue(Generic[T]):
    """Captures from ``first_capture`` on, every ``period``; a capture at ``t`` is delivered once
    ``t + latency <= now + slack``. Fallen more than a period behind (the process was suspended
    or overloaded), the schedule skips to ``now`` instead of making a burst of old captures."""

    def __init__(
        self, period: float, latency: float, first_capture: float, slack: float = 0.0
    ) -> None:
        self.period = period
        self.latency = latency
        self.slack = slack
        self.next_capture = first_capture
        self._pending: deque[tuple[float, T]] = deque()

    def step(self, now: float, capture: Callable[[float], T]) -> Sequence[tuple[float, T]]:
        """Make the captures due by ``now`` (``capture(t)`` is what is delivered for capture time
        ``t``), then return the ``(t, item)`` delivered by ``now``, oldest first."""
        nxt = self.next_capture
        if nxt <= now:
            pending, period = self._pending, self.period
            while nxt <= now:
                pending.append((nxt, capture(nxt)))
                nxt += period
                if nxt < now - period:
                    log.warning("camera fell %.2f s behind; skipping to now", now - nxt)
                    nxt = now
            self.next_capture = nxt
        pending = self._pending
        if not pending or pending[0][0] + self.latency > now + self.slack:
            return ()
        out = []
        while pending and pending[0][0] + self.latency <= now + self.slack:
            out.append(pending.popleft())
        return out

    def next_event(self) -> float:
        """When the next capture or delivery is due."""
        if self._pending:
            return min(self.next_capture, self._pending[0][0] + self.latency)
        return self.next_capture
