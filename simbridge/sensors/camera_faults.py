"""Camera faults on purpose (``simbridge serve --camera-fault KIND:START:DURATION[:VALUE]``):
a stage between the renderer and the MJPEG server.

Each :class:`CameraFault` acts from ``start_s`` after the vehicle armed, for ``duration_s``:

* ``freeze``: the frame delivered just before the window is delivered again in place of each
  new one (bit for bit: the same JPEG, the way a hung camera driver repeats its last buffer);
* ``black`` / ``white``: every frame all 0 / all 255 (a covered lens, a blinded sensor);
* ``drop``: VALUE percent of the frames are not delivered, chosen by the stage's seeded
  ``random.Random``;
* ``disconnect``: the stream closes its clients and refuses new ones (:attr:`connected`);
* ``latency``: frames are delivered VALUE ms later than the camera's own latency (a spike);
  never before the frame ahead of them, so the order holds.

Pure: :meth:`CameraFaultStage.step` takes the simulated time, whether the vehicle is armed and
the frames the camera delivered then, and returns what to publish now; no clock reads, no I/O.
Overlapping faults apply in the order above.
"""

from __future__ import annotations

import argparse
import enum
import logging
import math
import random
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

log = logging.getLogger(__name__)

Frame = NDArray[np.uint8]
_MAX_LATENCY_MS = 60_000.0  # ours: a longer "spike" is a disconnect


class CameraFaultKind(enum.Enum):
    FREEZE = "freeze"
    BLACK = "black"
    WHITE = "white"
    DROP = "drop"
    DISCONNECT = "disconnect"
    LATENCY = "latency"


_VALUE_WORDS = {CameraFaultKind.DROP: "the percent of frames dropped, 0..100",
                CameraFaultKind.LATENCY: "the extra delay in ms, > 0"}


class CameraFaultError(ValueError):
    """A camera fault that makes no sense (a negative start, a missing VALUE...)."""


@dataclass(frozen=True)
class CameraFault:
    """One fault: ``kind`` from ``start_s`` after arming for ``duration_s``; ``value`` is the
    drop percentage or the latency in ms (None for the other kinds)."""

    kind: CameraFaultKind
    start_s: float
    duration_s: float
    value: float | None = None

    def __post_init__(self) -> None:
        name = self.kind.value
        if not (math.isfinite(self.start_s) and self.start_s >= 0):
            raise CameraFaultError(f"{name}: START must be seconds >= 0, got {self.start_s}")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise CameraFaultError(f"{name}: DURATION must be seconds > 0, got {self.duration_s}")
        words = _VALUE_WORDS.get(self.kind)
        if words is None:
            if self.value is not None:
                raise CameraFaultError(f"{name} takes no VALUE")
            return
        v = self.value
        ok = v is not None and math.isfinite(v) and (
            0 <= v <= 100 if self.kind is CameraFaultKind.DROP else 0 < v <= _MAX_LATENCY_MS)
        if not ok:
            raise CameraFaultError(f"{name} needs VALUE, {words}; got {v}")

    def active(self, armed_for_s: float | None) -> bool:
        """Whether it acts ``armed_for_s`` after arming (None: not armed yet)."""
        return armed_for_s is not None and (
            self.start_s <= armed_for_s < self.start_s + self.duration_s)


def camera_fault_arg(text: str) -> CameraFault:
    """An argparse type: ``KIND:START:DURATION[:VALUE]``."""
    parts = text.split(":")
    kinds = ", ".join(k.value for k in CameraFaultKind)
    try:
        kind = CameraFaultKind(parts[0])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: unknown camera fault {parts[0]!r}; one of {kinds}") from None
    if len(parts) not in (3, 4):
        raise argparse.ArgumentTypeError(f"{text!r}: want KIND:START:DURATION[:VALUE]")
    try:
        numbers = [float(p) for p in parts[1:]]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: START, DURATION and VALUE are numbers") \
            from None
    try:
        return CameraFault(kind, numbers[0], numbers[1], numbers[2] if len(numbers) > 2 else None)
    except CameraFaultError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


def add_camera_fault_argument(group: argparse._ArgumentGroup) -> None:
    """--camera-fault, repeatable (``args.camera_fault``: a list of :class:`CameraFault`)."""
    group.add_argument(
        "--camera-fault", metavar="KIND:START:DURATION[:VALUE]", action="append", default=[],
        type=camera_fault_arg,
        help="misbehave on purpose, START s after the vehicle armed, for DURATION s; "
        "repeatable. KIND: freeze (the last frame repeated), black, white, drop (VALUE "
        "percent of frames, seeded by --seed), disconnect (the MJPEG stream drops its "
        "clients and refuses new ones), latency (VALUE ms of extra delivery delay)"
        "%(default).0s")


@dataclass
class CameraFaultStats:
    """What the stage did so far, logged each time the active faults change."""

    frozen: int = 0
    blanked: int = 0
    dropped: int = 0
    delayed: int = 0

    def line(self) -> str:
        return ", ".join(f"{v} {k}" for k, v in vars(self).items())


class CameraFaultStage:
    """Applies a list of :class:`CameraFault` to the delivered frames (module docstring)."""

    def __init__(self, faults: Sequence[CameraFault], seed: int) -> None:
        self.faults = tuple(faults)
        self.stats = CameraFaultStats()
        self.connected = True
        self._rng = random.Random(f"camera-faults:{seed}")
        self._armed_at_s: float | None = None
        self._last: Frame | None = None  # the newest frame the camera delivered
        self._held: Frame | None = None  # what a freeze repeats
        self._queue: deque[tuple[float, float, Frame]] = deque()  # (due, capture, frame)
        self._active: frozenset[CameraFaultKind] = frozenset()

    def step(self, now_s: float, armed: bool,
             delivered: Sequence[tuple[float, Frame]]) -> list[tuple[float, Frame]]:
        """The ``(capture time, frame)`` to publish at ``now_s``, given what the camera
        ``delivered`` now and whether the vehicle is ``armed``."""
        if armed and self._armed_at_s is None:
            self._armed_at_s = now_s
        elif not armed:
            self._armed_at_s = None
        since = None if self._armed_at_s is None else now_s - self._armed_at_s
        active = {f.kind: f for f in self.faults if f.active(since)}
        if active.keys() != self._active:
            log.info("camera faults now: %s (frames so far: %s)",
                     ", ".join(k.value for k in active) or "none (the camera is healthy)",
                     self.stats.line())
            self._active = frozenset(active)
        self.connected = CameraFaultKind.DISCONNECT not in active
        delay_s = sum(f.value or 0.0 for f in self.faults
                      if f.kind is CameraFaultKind.LATENCY and f.active(since)) / 1000
        for capture_s, frame in delivered:
            out = self._faulted(frame, active)
            if out is None:
                continue
            due = now_s + delay_s
            if self._queue:
                due = max(due, self._queue[-1][0])
            if delay_s > 0:
                self.stats.delayed += 1
            self._queue.append((due, capture_s, out))
        ready = []
        while self._queue and self._queue[0][0] <= now_s:
            _, capture_s, frame = self._queue.popleft()
            ready.append((capture_s, frame))
        return ready

    def _faulted(self, frame: Frame, active: dict[CameraFaultKind, CameraFault]) -> Frame | None:
        previous, self._last = self._last, frame
        if CameraFaultKind.FREEZE in active:
            if self._held is None:
                self._held = previous if previous is not None else frame
            frame = self._held
            self.stats.frozen += 1
        else:
            self._held = None
        if CameraFaultKind.BLACK in active or CameraFaultKind.WHITE in active:
            level = 0 if CameraFaultKind.BLACK in active else 255
            frame = np.full_like(frame, level)
            self.stats.blanked += 1
        drop = active.get(CameraFaultKind.DROP)
        if drop is not None and 100 * self._rng.random() < (drop.value or 0.0):
            self.stats.dropped += 1
            return None
        return frame
