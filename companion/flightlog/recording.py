"""Recording a flight: the pilot wrapper that logs every core call, the log folder, the
log handler, and what the log says about the software that flew."""

from __future__ import annotations

import datetime as dt
import logging
import platform
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from companion import __version__
from companion.core.ips import IpsResult
from companion.core.params import PilotParams
from companion.core.pilot import CorePilot, PilotWrapper
from companion.core.types import Decision, Telemetry
from companion.flightlog import schema as s
from companion.flightlog.writer import FlightLogError, FlightRecorder

log = logging.getLogger(__name__)

class RecordingPilot(PilotWrapper):
    """A pilot that records every call into ``recorder`` and forwards it to ``pilot``.

    The record is the exact call sequence the core saw, which is what replay re-drives:
    each frame is written before the call (so a frame the IPS rejects is kept too), its
    IpsResult and each step's decision after. ``frame_time`` says what ``t_s`` of on_frame
    is: "arrival" (real time: the frame's arrival; capture time unknown) or "capture"
    (lockstep: the render time; it arrives ``latency_s`` later). ``time_ns`` maps flight
    time to the MCAP log time (nanoseconds since the Unix epoch).
    """

    def __init__(self, pilot: CorePilot, recorder: FlightRecorder, params: PilotParams,
                 width_px: int, height_px: int, *, frame_time: str = "arrival",
                 latency_s: float = 0.0, time_ns: Callable[[float], int] | None = None,
                 preset: str | None = None) -> None:
        if frame_time not in ("arrival", "capture"):
            raise ValueError(f"frame_time must be 'arrival' or 'capture', not {frame_time!r}")
        self._pilot = pilot
        self.recorder = recorder
        self._capture = frame_time == "capture"
        self._latency_s = latency_s
        t0_ns = time.time_ns()
        self._time_ns = time_ns or (lambda t: t0_ns + round(t * 1e9))
        self._call = 0
        meta = {"params": s.dumps(s.params_to_json(params)), "width_px": str(width_px),
                "height_px": str(height_px), "frame_time": frame_time}
        if preset is not None:
            meta["preset"] = preset
        recorder.metadata(s.META_PILOT, meta)

    @property
    def pilot(self) -> CorePilot:
        return self._pilot

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> IpsResult:
        if not _recordable(frame_rgb):  # the IPS rejects it before any state changes
            return self.pilot.on_frame(t_s, frame_rgb)
        call, self._call = self._call, self._call + 1
        capture = t_s if self._capture else None
        arrival = t_s + self._latency_s if self._capture else t_s
        time_ns = self._time_ns(t_s)
        self.recorder.frame(call, t_s, capture, arrival, frame_rgb, time_ns, time_ns)
        try:
            result = self.pilot.on_frame(t_s, frame_rgb)
        except ValueError as exc:  # FrameError: recorded, so the replay expects it too
            self.recorder.ips(call, t_s, s.ips_error_json(str(exc)), time_ns)
            raise
        self.recorder.ips(call, t_s, s.ips_to_json(result), time_ns)
        return result

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        call, self._call = self._call, self._call + 1
        decision = self.pilot.step(t_s, telemetry)
        self.recorder.step(call, t_s, telemetry, decision, self._time_ns(t_s))
        return decision


def _recordable(frame: object) -> bool:
    """An (H, W, 3) uint8 array: what a PNG holds losslessly and the IPS accepts."""
    return (isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.ndim == 3
            and frame.shape[2] == 3)


_LEVELS = ((logging.CRITICAL, 5), (logging.ERROR, 4), (logging.WARNING, 3), (logging.INFO, 2))


class LogLineSink(Protocol):
    """Where log lines go: a :class:`FlightRecorder`, or a live view publishing them."""

    def log_line(self, time_ns: int, level: int, message: str, name: str, file: str,
                 line: int) -> None: ...


class RecorderLogHandler(logging.Handler):
    """Copies log records into the ``/log`` topic (foxglove.Log) of a flight log or a live
    view."""

    def __init__(self, recorder: LogLineSink, level: int = logging.INFO) -> None:
        super().__init__(level)
        self.recorder = recorder

    def emit(self, record: logging.LogRecord) -> None:
        if record.name.startswith("companion.flightlog"):
            return  # the recorder's own trouble must not feed back into it
        level = next((v for lv, v in _LEVELS if record.levelno >= lv), 1)
        try:
            message = record.getMessage()
        except Exception:  # a bad format string must not break the flight
            message = str(record.msg)
        self.recorder.log_line(round(record.created * 1e9), level, message, record.name,
                               record.pathname, record.lineno)


def default_log_dir(now: dt.datetime | None = None, parent: Path | None = None) -> Path:
    """``flight-YYYYmmdd-HHMMSS`` in ``parent`` (default: the current directory), made unique."""
    stamp = (now or dt.datetime.now()).strftime("%Y%m%d-%H%M%S")
    base = (parent or Path.cwd()) / f"flight-{stamp}"
    path, n = base, 2
    while path.exists():
        path, n = base.with_name(f"{base.name}-{n}"), n + 1
    return path


def prepare_log_dir(path: Path | None) -> Path:
    """Create the log folder (``path``, or a new dated one); refuse one that holds a log."""
    folder = Path(path) if path is not None else default_log_dir()
    if (folder / s.LOG_FILE).exists():
        raise FlightLogError(f"{folder} already holds a flight log ({s.LOG_FILE}); choose "
                             "another --log folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FlightLogError(f"cannot create log folder {folder}: {exc}") from None
    return folder


def _git_commit() -> str:
    repo = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "-C", str(repo), "describe", "--always", "--dirty",
                              "--abbrev=12"], capture_output=True, text=True, timeout=2.0)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def flight_info(source: str, clock: str, tlog: str, **extra: str) -> dict[str, str]:
    """The ``redline.flight`` metadata: format, software versions, where and when it flew.

    ``clock`` says what the times are ("wall" or "simulated"); ``tlog`` names the MAVLink log
    beside this file, or says why there is none.
    """
    import mcap

    info = {
        "format": s.FORMAT,
        "format_version": str(s.FORMAT_VERSION),
        "source": source,
        "companion_version": __version__,
        "git": _git_commit(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "mcap": getattr(mcap, "__version__", "unknown"),
        "host": platform.node(),
        "started_utc": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "clock": clock,
        "times": "t_s: seconds since the take-off command on the flight's clock",
        "tlog": tlog,
    }
    info.update(extra)
    return info
