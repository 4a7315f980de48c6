"""What a flight hands its live views (the browser page, Foxglove): the newest of each value,
handed over without ever making the flight loop wait.

:class:`LivePilot` wraps the pilot the flight loop calls, as the flight log's recorder does,
and publishes each call into a :class:`LiveFeed`. Publishing is a few reference assignments and
appends (each atomic under the interpreter's lock): no lock taken, no copy, no encoding; the
views read the feed from their own threads and do the drawing and encoding there
(docs/design.md, "Live views").
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from companion.core.ips import IpsResult
from companion.core.pilot import CorePilot, PilotWrapper
from companion.core.types import Decision, Telemetry


@dataclass(frozen=True)
class LiveParams:
    """How much of a flight the feed keeps for a view that opens mid-flight."""

    path_period_s: float = 0.05  # the path and setpoint history: one sample each 50 ms (ours)
    path_max: int = 24_000  # ... at most this many (20 minutes at 20 Hz; ours)
    rate_window: int = 30  # frame rate and latency over the last this many frames (ours)
    record_max: int = 2_000  # a subscriber's queue of every call (~5 s at 200 Hz + frames)

    def __post_init__(self) -> None:
        if self.path_period_s <= 0 or min(self.path_max, self.rate_window, self.record_max) < 2:
            raise ValueError("path_period_s must be > 0; path_max, rate_window, record_max >= 2")


class FrameRecord(NamedTuple):
    """One ``on_frame`` call: the frame (the caller's array, not a copy) and what the IPS said."""

    call: int
    t_s: float
    time_ns: int  # Unix time of t_s, as the flight log stamps it
    rgb: NDArray[np.uint8]
    result: IpsResult | None  # None: the frame was rejected (``error`` says why)
    error: str | None


class StepRecord(NamedTuple):
    """One ``step`` call: the telemetry in, the decision out."""

    call: int
    t_s: float
    time_ns: int
    telemetry: Telemetry
    decision: Decision


class PathSample(NamedTuple):
    """The vehicle and its setpoint at ``t_s``, NED metres."""

    t_s: float
    position_ned_m: tuple[float, float, float]
    setpoint_ned_m: tuple[float, float, float]


Record = FrameRecord | StepRecord


class LiveFeed:
    """The newest frame and step of a flight, the path so far, frame rate and latency.

    Written by one thread (the flight loop, through :class:`LivePilot`), read by any number.
    """

    def __init__(self, params: LiveParams | None = None) -> None:
        self.params = params or LiveParams()
        self.frame: FrameRecord | None = None
        self.step: StepRecord | None = None
        self.path: list[PathSample] = []  # appended only: a reader keeps its own index
        self.frames = 0
        self.steps = 0
        self._frame_times: collections.deque[float] = collections.deque(
            maxlen=self.params.rate_window)
        self._latencies: collections.deque[float] = collections.deque(
            maxlen=self.params.rate_window)
        self._awaiting_step: float | None = None  # a frame's time, until a step acts on it
        self._subscribers: list[collections.deque[Record]] = []

    def subscribe(self) -> collections.deque[Record]:
        """A queue of every call from now on; the oldest are dropped when the reader lags."""
        queue: collections.deque[Record] = collections.deque(maxlen=self.params.record_max)
        self._subscribers = [*self._subscribers, queue]
        return queue

    def publish_frame(self, record: FrameRecord) -> None:
        self.frame = record
        self.frames += 1
        self._frame_times.append(record.t_s)
        self._awaiting_step = record.t_s
        for queue in self._subscribers:
            queue.append(record)

    def publish_step(self, record: StepRecord) -> None:
        self.step = record
        self.steps += 1
        if self._awaiting_step is not None:
            self._latencies.append(record.t_s - self._awaiting_step)
            self._awaiting_step = None
        path = self.path
        if (len(path) < self.params.path_max
                and (not path or record.t_s - path[-1].t_s >= self.params.path_period_s)):
            sp = record.decision.setpoint
            path.append(PathSample(record.t_s, record.telemetry.position_ned_m,
                                   (sp.north_m, sp.east_m, sp.down_m)))
        for queue in self._subscribers:
            queue.append(record)

    def frame_call(self) -> int:
        """The newest frame's call number; -1 before the first."""
        frame = self.frame
        return -1 if frame is None else frame.call

    def frame_rate_hz(self) -> float | None:
        """Frames per second over the last ``rate_window`` frames."""
        times = list(self._frame_times)
        if len(times) < 2 or times[-1] <= times[0]:
            return None
        return (len(times) - 1) / (times[-1] - times[0])

    def latency_s(self) -> float | None:
        """Median time from a frame's arrival to the decision of the step that acted on it."""
        values = list(self._latencies)
        return float(np.median(values)) if values else None

    def status(self) -> dict[str, Any]:
        """The flight's state as JSON: mission state and reason, position, setpoint, rates."""
        step = self.step
        out: dict[str, Any] = {"frames": self.frames, "steps": self.steps,
                               "frame_rate_hz": self.frame_rate_hz(),
                               "latency_ms": _ms(self.latency_s()), "state": None}
        if step is not None:
            d, tel = step.decision, step.telemetry
            sp = d.setpoint
            out.update(t_s=step.t_s, state=d.state.name, reason=d.reason, land=d.land,
                       position_ned_m=list(tel.position_ned_m),
                       setpoint_ned_m=[sp.north_m, sp.east_m, sp.down_m],
                       yaw_rad=tel.yaw_rad, height_m=tel.height_m)
        return out


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else 1e3 * seconds


class LivePilot(PilotWrapper):
    """A pilot that publishes every call into ``feed`` and forwards it to ``pilot``;
    ``time_ns`` maps flight time to Unix time (as the flight log's recorder is given)."""

    def __init__(self, pilot: CorePilot, feed: LiveFeed,
                 time_ns: Callable[[float], int]) -> None:
        self._pilot = pilot
        self.feed = feed
        self._time_ns = time_ns
        self._call = 0

    @property
    def pilot(self) -> CorePilot:
        return self._pilot

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> IpsResult:
        call, self._call = self._call, self._call + 1
        try:
            result = self.pilot.on_frame(t_s, frame_rgb)
        except ValueError as exc:  # FrameError: the view says so
            self.feed.publish_frame(FrameRecord(call, t_s, self._time_ns(t_s), frame_rgb, None,
                                                str(exc)))
            raise
        self.feed.publish_frame(FrameRecord(call, t_s, self._time_ns(t_s), frame_rgb, result,
                                            None))
        return result

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        call, self._call = self._call, self._call + 1
        decision = self.pilot.step(t_s, telemetry)
        self.feed.publish_step(StepRecord(call, t_s, self._time_ns(t_s), telemetry, decision))
        return decision
