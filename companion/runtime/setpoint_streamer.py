"""The setpoint stream: the newest setpoint sent to the vehicle at a steady rate."""

from __future__ import annotations

import logging
import threading

import numpy as np

from companion.adapters.vehicle_link import LinkError, VehicleLink
from companion.clock import Clock
from companion.core.types import Setpoint

log = logging.getLogger(__name__)


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


class SetpointStreamer:
    """Sends the newest setpoint at a steady rate from its own thread.

    Its own thread keeps the stream steady while the mission thread waits on a command's ACK
    (PX4 falls out of OFFBOARD after 1 s without setpoints). A setpoint planned on a new frame
    does not wait for the next period: it is sent at once, from the caller's thread. The
    streamer measures the stream's intervals, its longest gap between two setpoints sent (from
    either thread, while it streams) and the frame-to-setpoint latency. It is the last
    gate before the wire: a setpoint that is not finite is never sent (the previous one stays).
    """

    def __init__(self, link: VehicleLink, rate_hz: float, clock: Clock) -> None:
        self._link = link
        self._period_s = 1.0 / rate_hz
        self._clock = clock
        self._lock = threading.Lock()
        self._setpoint: Setpoint | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.sent = 0
        self.refused = 0  # setpoints that were not finite
        self.first_sent_s: float | None = None
        self.intervals_s: list[float] = []
        self.gap_max_s = 0.0  # longest time between two setpoints sent while streaming
        self._last_sent_s: float | None = None  # None: not streaming since the last start
        self.latencies_s: list[float] = []

    @property
    def running(self) -> bool:
        return self._thread is not None

    def update(self, setpoint: Setpoint, frame_s: float | None = None) -> None:
        """The setpoint to stream from now on; ``frame_s`` (its frame's arrival) sends it now."""
        if not setpoint.is_finite():
            self.refused += 1
            log.error("setpoint %s is not finite: not sent (%d refused)", setpoint, self.refused)
            return
        with self._lock:
            self._setpoint = setpoint
        if frame_s is not None and self._thread is not None:  # only while streaming
            self._send(setpoint)
            self.latencies_s.append(self._clock.now() - frame_s)

    def _send(self, setpoint: Setpoint) -> None:
        try:
            self._link.send_setpoint(setpoint)
        except LinkError as exc:
            log.debug("setpoint not sent: %s", exc)
            return
        now = self._clock.now()
        with self._lock:
            if self._last_sent_s is not None:
                self.gap_max_s = max(self.gap_max_s, now - self._last_sent_s)
            self._last_sent_s = now

    def start(self) -> None:
        if self._thread is None:
            self._last_sent_s = None  # a gap while stopped is not the stream's
            self._stop.clear()
            self._thread = threading.Thread(target=self._loop, name="setpoints", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """Stop sending (the mission no longer commands the vehicle)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        self._thread = None

    def _loop(self) -> None:
        next_s = self._clock.now()
        last_s: float | None = None
        while not self._stop.is_set():
            with self._lock:
                setpoint = self._setpoint
            now = self._clock.now()
            if setpoint is not None:
                self._send(setpoint)
                self.sent += 1
                if self.first_sent_s is None:
                    self.first_sent_s = now
                if last_s is not None:
                    self.intervals_s.append(now - last_s)
                last_s = now
            next_s += self._period_s
            if next_s < now - self._period_s:  # fell behind (paused): restart the schedule
                next_s = now + self._period_s
            self._clock.sleep(next_s - self._clock.now())

    def stats(self) -> dict[str, float | int | None]:
        intervals = self.intervals_s
        return {
            "setpoints_sent": self.sent,
            "setpoints_refused": self.refused,
            "setpoint_interval_mean_s": float(np.mean(intervals)) if intervals else None,
            "setpoint_interval_std_s": float(np.std(intervals)) if intervals else None,
            "setpoint_interval_max_s": max(intervals) if intervals else None,
            "setpoint_gap_max_s": self.gap_max_s if self.sent else None,
            "frame_to_setpoint_median_s": _percentile(self.latencies_s, 50),
            "frame_to_setpoint_p99_s": _percentile(self.latencies_s, 99),
        }
