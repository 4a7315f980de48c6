"""The vehicle's pose at a frame's capture time, from telemetry samples (pure: no I/O, no clock).

Each telemetry stream (LOCAL_POSITION_NED, ATTITUDE, ...) is a :class:`SampleStream`: samples
stamped with the *vehicle's* clock (``time_boot_ms`` / ``time_usec``) and the local time they
arrived. The offset between the two clocks is estimated per stream as the smallest
``t_local - t_vehicle`` seen over the last ``clock_window_s`` (the least-delayed sample bounds the
transport delay; the window follows a vehicle clock that drifts, e.g. a SITL slower than real
time). A local capture time then maps to vehicle time, where the pose is

* interpolated between the two samples around it (position linearly, attitude by slerp) when
  they are at most ``max_gap_s`` apart (else :class:`TelemetryTooSlowError`);
* extrapolated from the newest sample (position with its velocity when the stream has one,
  attitude held) when the capture time is past it by at most ``max_extrapolation_s``, and the
  last two samples are at most ``max_gap_s`` apart (else :class:`TelemetryStaleError` /
  :class:`TelemetryTooSlowError`).

:class:`PoseEstimator` combines a position and an attitude stream (whichever of the received
kinds can answer for the capture time) and :class:`TrackPlacement` moves the pose into the
track's frame.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from simbridge.vehicle.rotation import rotation_from_quaternion

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # (w, x, y, z), body FRD -> local NED

_RESET_BACKWARDS_S = 1.0  # vehicle clock jumping back by more than this: a reboot, start over


class FollowError(RuntimeError):
    """Base of the camera bridge's errors."""


class TelemetryUnavailableError(FollowError):
    """No pose can be given for a frame; ``reason`` says why in a sentence."""

    kind = "unavailable"

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class NoTelemetryError(TelemetryUnavailableError):
    """Not enough samples yet (none, or one) of a stream the pose needs."""

    kind = "missing"


class TelemetryStaleError(TelemetryUnavailableError):
    """The newest sample is older than the capture time by more than allowed."""

    kind = "stale"


class TelemetryTooSlowError(TelemetryUnavailableError):
    """Samples too far apart for the frame rate."""

    kind = "too slow"


@dataclass(frozen=True)
class TimingParams:
    """How far the bridge trusts telemetry for a frame."""

    # Longest gap between two samples a frame may be rendered across. 0.1 s: at the Mambo's
    # ~0.5 m/s cruise the view moves 5 cm, a twentieth of the ~0.9 m footprint of the 45 deg
    # camera at 1.1 m (ours). The bridge also caps it at one frame period (see required_gap_s).
    max_gap_s: float = 0.1
    # How far past the newest sample a pose may be carried forward (ours: one max gap).
    max_extrapolation_s: float = 0.1
    clock_window_s: float = 2.0  # window of the clock-offset minimum (ours; >> jitter, << drift)
    history_s: float = 3.0  # samples kept per stream (ours; > latency + max gap)

    def __post_init__(self) -> None:
        for name in ("max_gap_s", "max_extrapolation_s", "clock_window_s", "history_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number of seconds, got {value!r}")

    def required_gap_s(self, frame_period_s: float) -> float:
        """The gap frames at this period tolerate: ``max_gap_s``, at most one frame period."""
        return min(self.max_gap_s, frame_period_s)


@dataclass(frozen=True)
class PositionSample:
    """Local NED position (m) and, when the message carries it, velocity (m/s)."""

    t_s: float  # vehicle clock
    position_ned_m: Vec3
    velocity_ned_m_s: Vec3 | None = None


@dataclass(frozen=True)
class AttitudeSample:
    """Body FRD -> local NED attitude as a unit quaternion (w, x, y, z)."""

    t_s: float  # vehicle clock
    quaternion: Quat


S = TypeVar("S", PositionSample, AttitudeSample)


class SampleStream(Generic[S]):
    """One telemetry stream: samples on the vehicle's clock and that clock's offset to ours."""

    def __init__(self, name: str, params: TimingParams) -> None:
        self.name = name
        self.params = params
        self._samples: deque[S] = deque()
        self._arrivals: deque[float] = deque()  # local receipt times, for the rate
        self._offsets: deque[tuple[float, float]] = deque()  # (t_local, offset), increasing
        self.resets = 0
        self._trimmed = False  # samples dropped from the old end (history full)

    def __len__(self) -> int:
        return len(self._samples)

    @property
    def newest(self) -> S | None:
        return self._samples[-1] if self._samples else None

    def add(self, t_local_s: float, sample: S) -> bool:
        """Add a sample received at ``t_local_s``; False for a duplicate or late one (dropped)."""
        newest = self.newest
        if newest is not None and sample.t_s <= newest.t_s:
            if sample.t_s >= newest.t_s - _RESET_BACKWARDS_S:
                return False  # a repeat or out of order: keep the timeline monotonic
            self._clear()  # the vehicle rebooted (or its clock was reset)
            self.resets += 1
        self._samples.append(sample)
        self._arrivals.append(t_local_s)
        offset = t_local_s - sample.t_s
        while self._offsets and self._offsets[-1][1] >= offset:
            self._offsets.pop()  # a sliding minimum: older, larger offsets can never win again
        self._offsets.append((t_local_s, offset))
        p = self.params
        while len(self._offsets) > 1 and self._offsets[0][0] < t_local_s - p.clock_window_s:
            self._offsets.popleft()
        while len(self._samples) > 2 and self._samples[0].t_s < sample.t_s - p.history_s:
            self._samples.popleft()
            self._trimmed = True
        while self._arrivals and self._arrivals[0] < t_local_s - p.history_s:
            self._arrivals.popleft()
        return True

    def _clear(self) -> None:
        self._trimmed = False
        self._samples.clear()
        self._arrivals.clear()
        self._offsets.clear()

    @property
    def offset_s(self) -> float | None:
        """Local minus vehicle clock (the least-delayed sample of the window), or None."""
        return self._offsets[0][1] if self._offsets else None

    def to_vehicle_time(self, t_local_s: float) -> float | None:
        offset = self.offset_s
        return None if offset is None else t_local_s - offset

    def rate_hz(self, t_local_s: float, window_s: float = 1.0) -> float:
        """Samples received per second over the last ``window_s``."""
        n = sum(1 for t in self._arrivals if t_local_s - window_s < t <= t_local_s)
        return n / window_s

    def around(self, t_local_s: float, max_gap_s: float, max_extrapolation_s: float
               ) -> tuple[S, S, float]:
        """The samples for a frame at ``t_local_s``, whose vehicle time is ``tv``: ``(a, b, tv)``
        with ``a.t <= tv <= b.t`` to interpolate, or ``(previous, newest, tv)`` with ``tv`` past
        the newest to extrapolate. Raises a :class:`TelemetryUnavailableError` saying why not."""
        samples = self._samples
        tv = self.to_vehicle_time(t_local_s)
        if tv is None or len(samples) < 2:
            have = "no" if not samples else "only one"
            raise NoTelemetryError(f"{have} {self.name} sample yet")
        newest = samples[-1]
        if tv > newest.t_s:
            ahead = tv - newest.t_s
            if ahead > max_extrapolation_s:
                raise TelemetryStaleError(
                    f"telemetry stale: the newest {self.name} is {ahead:.2f} s older than the "
                    f"frame (at most {max_extrapolation_s:.2f} s allowed)"
                )
            prev = samples[-2]
            gap = newest.t_s - prev.t_s
            if gap > max_gap_s:
                raise TelemetryTooSlowError(_too_slow(self.name, gap, max_gap_s))
            return prev, newest, tv
        if tv < samples[0].t_s:
            if not self._trimmed:
                raise NoTelemetryError(f"no {self.name} sample from before the frame yet")
            raise TelemetryStaleError(
                f"frame at {samples[0].t_s - tv:.2f} s before the oldest {self.name} kept "
                "(camera latency longer than the telemetry history?)"
            )
        lo, hi = 0, len(samples) - 1  # invariant: samples[lo].t <= tv <= samples[hi].t
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if samples[mid].t_s <= tv:
                lo = mid
            else:
                hi = mid
        a, b = samples[lo], samples[hi]
        if b.t_s - a.t_s > max_gap_s:
            raise TelemetryTooSlowError(_too_slow(self.name, b.t_s - a.t_s, max_gap_s))
        return a, b, tv


def _too_slow(name: str, gap_s: float, max_gap_s: float) -> str:
    return (
        f"telemetry too slow: {name} samples {gap_s:.3f} s apart ({1 / gap_s:.1f} Hz); frames "
        f"need them at most {max_gap_s:.3f} s apart (>= {1 / max_gap_s:.0f} Hz)"
    )


def lerp_position(a: PositionSample, b: PositionSample, tv: float) -> Vec3:
    """Position at vehicle time ``tv``: linear between a and b, or extrapolated past b."""
    if tv > b.t_s and b.velocity_ned_m_s is not None:
        dt = tv - b.t_s
        p, v = b.position_ned_m, b.velocity_ned_m_s
        return (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt)
    if tv >= b.t_s:
        return b.position_ned_m  # no velocity: hold the newest
    u = (tv - a.t_s) / (b.t_s - a.t_s)
    pa, pb = a.position_ned_m, b.position_ned_m
    return (pa[0] + u * (pb[0] - pa[0]), pa[1] + u * (pb[1] - pa[1]), pa[2] + u * (pb[2] - pa[2]))


def slerp(qa: Quat, qb: Quat, u: float) -> Quat:
    """Spherical interpolation of unit quaternions (shortest way), u in [0, 1]."""
    dot = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3]
    if dot < 0.0:  # q and -q are the same rotation: take the short arc
        qb, dot = (-qb[0], -qb[1], -qb[2], -qb[3]), -dot
    if dot > 0.9995:  # nearly equal: normalised lerp is exact enough and stable
        q = tuple(x + u * (y - x) for x, y in zip(qa, qb, strict=True))
    else:
        theta = math.acos(dot)
        sa, sb = math.sin((1.0 - u) * theta), math.sin(u * theta)
        s = math.sin(theta)
        q = tuple((sa * x + sb * y) / s for x, y in zip(qa, qb, strict=True))
    return normalise(q)


def normalise(q: Iterable[float]) -> Quat:
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (math.isfinite(n) and n > 1e-9):
        raise ValueError(f"not a rotation quaternion: {(w, x, y, z)!r}")
    return (w / n, x / n, y / n, z / n)


def interpolate_attitude(a: AttitudeSample, b: AttitudeSample, tv: float) -> Quat:
    """Attitude at vehicle time ``tv``: slerp between a and b, held past b."""
    if tv >= b.t_s:
        return b.quaternion
    return slerp(a.quaternion, b.quaternion, (tv - a.t_s) / (b.t_s - a.t_s))


@dataclass(frozen=True)
class Pose:
    """The vehicle's pose for one frame, and how it was obtained."""

    t_local_s: float
    position_ned_m: Vec3
    quaternion: Quat  # body FRD -> local NED
    extrapolated_s: float  # how far past the newest sample (0: interpolated)
    sources: tuple[str, str]  # (position stream, attitude stream)

    def rotation_body_to_ned(self) -> NDArray[np.float64]:
        return np.array(rotation_from_quaternion(*self.quaternion), dtype=np.float64)


class PoseEstimator:
    """Position and attitude streams by message name; :meth:`pose_at` answers for a frame."""

    def __init__(self, params: TimingParams, frame_period_s: float) -> None:
        self.params = params
        self.max_gap_s = params.required_gap_s(frame_period_s)
        self.positions: dict[str, SampleStream[PositionSample]] = {}
        self.attitudes: dict[str, SampleStream[AttitudeSample]] = {}

    def add_position(self, source: str, t_local_s: float, sample: PositionSample) -> bool:
        stream = self.positions.get(source)
        if stream is None:
            stream = self.positions[source] = SampleStream(source, self.params)
        return stream.add(t_local_s, sample)

    def add_attitude(self, source: str, t_local_s: float, sample: AttitudeSample) -> bool:
        stream = self.attitudes.get(source)
        if stream is None:
            stream = self.attitudes[source] = SampleStream(source, self.params)
        return stream.add(t_local_s, sample)

    def newest_position(self) -> PositionSample | None:
        """The freshest position sample of any stream (e.g. to place the track at start)."""
        best = _freshest(self.positions.values())
        return None if best is None else best.newest

    def rate_hz(self, t_local_s: float) -> tuple[float, float]:
        """Best (position, attitude) stream rates over the last second."""
        return (max((s.rate_hz(t_local_s) for s in self.positions.values()), default=0.0),
                max((s.rate_hz(t_local_s) for s in self.attitudes.values()), default=0.0))

    def pose_at(self, t_local_s: float) -> Pose:
        """The pose at local time ``t_local_s``; raises :class:`TelemetryUnavailableError`."""
        g, x = self.max_gap_s, self.params.max_extrapolation_s
        pos_name, (pa, pb, tp) = _first_answer(self.positions, t_local_s, g, x, "position")
        att_name, (qa, qb, tq) = _first_answer(self.attitudes, t_local_s, g, x, "attitude")
        return Pose(
            t_local_s,
            lerp_position(pa, pb, tp),
            interpolate_attitude(qa, qb, tq),
            max(0.0, tp - pb.t_s, tq - qb.t_s),
            (pos_name, att_name),
        )


def _freshest(streams: Iterable[SampleStream[S]]) -> SampleStream[S] | None:
    best: SampleStream[S] | None = None
    for s in streams:
        if s.newest is not None and s.offset_s is not None and (
            best is None or s.newest.t_s + s.offset_s > _local_newest(best)
        ):
            best = s
    return best


def _local_newest(stream: SampleStream[S]) -> float:
    newest, offset = stream.newest, stream.offset_s
    assert newest is not None and offset is not None
    return newest.t_s + offset


def _first_answer(streams: dict[str, SampleStream[S]], t_local_s: float, max_gap_s: float,
                  max_extrapolation_s: float, what: str) -> tuple[str, tuple[S, S, float]]:
    """The first stream (freshest first) that can answer, or the freshest one's refusal."""
    ready = (s for s in streams.values() if s.newest is not None and s.offset_s is not None)
    ranked = sorted(ready, key=_local_newest, reverse=True)
    if not ranked:
        raise NoTelemetryError(f"no {what} telemetry received yet")
    first_error: TelemetryUnavailableError | None = None
    for stream in ranked:
        try:
            return stream.name, stream.around(t_local_s, max_gap_s, max_extrapolation_s)
        except TelemetryUnavailableError as exc:
            first_error = first_error or exc
    assert first_error is not None
    raise first_error


@dataclass(frozen=True)
class TrackPlacement:
    """Where the track lies in the vehicle's local frame: the track's (0, 0) at local
    ``origin_ne_m`` (m), its north axis turned ``yaw_rad`` clockwise from local north, and the
    floor at local down = ``floor_down_m``."""

    origin_ne_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    floor_down_m: float = 0.0

    def __post_init__(self) -> None:
        values = (*self.origin_ne_m, self.yaw_rad, self.floor_down_m)
        if len(self.origin_ne_m) != 2 or not all(math.isfinite(v) for v in values):
            raise ValueError(f"track placement must be finite numbers, got {self!r}")

    def to_track(self, position_ned_m: Vec3, rotation_body_to_ned: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The vehicle pose (local NED) as a pose in the track's NED frame."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dn = position_ned_m[0] - self.origin_ne_m[0]
        de = position_ned_m[1] - self.origin_ne_m[1]
        # track -> local is a turn by +yaw about down; local -> track is its transpose.
        r_local_to_track = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        p = np.array([c * dn + s * de, -s * dn + c * de, position_ned_m[2] - self.floor_down_m])
        return p, r_local_to_track @ rotation_body_to_ned
