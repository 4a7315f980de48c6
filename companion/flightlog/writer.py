"""Writing a flight log as the flight goes: the MCAP file, and the MAVLink .tlog beside it.

Crash safety: MCAP chunks are closed and handed to the operating system every
``chunk_period_s`` of flight time (one second by default), so a process killed mid-flight
leaves every chunk before the last second readable; the reader stops cleanly at the torn
record. The .tlog is written unbuffered, one ``write`` per packet.

:class:`FlightRecorder` is the one object the rest of the companion talks to. In background
mode (real-time flights) each call only queues the record and a writer thread encodes the PNG,
writes, flushes and fsyncs, so a slow SD card never stalls the 5 ms planner loop; a writer
error is logged once and recording stops, the flight goes on.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import cv2
import numpy as np
from mcap.writer import CompressionType, Writer
from numpy.typing import NDArray

from companion.core.types import Decision, Telemetry
from companion.flightlog import schema as s

log = logging.getLogger(__name__)


class FlightLogError(RuntimeError):
    """A flight log cannot be written, found or read; the message says which file and why."""


@dataclass(frozen=True)
class WriterParams:
    """How a log is written."""

    chunk_period_s: float = 1.0  # close an MCAP chunk every second of flight (crash safety)
    chunk_bytes: int = 1 << 20  # ... or when it holds this much (mcap's default chunk size)
    png_level: int = 1  # zlib level of the frame PNGs: 1 is fastest, sizes within ~10% of 9
    fsync: bool = False  # also fsync at each chunk (power loss, not only a killed process)
    queue_max: int = 20_000  # background mode: records waiting (~10 s at 200 Hz + frames)

    def __post_init__(self) -> None:
        if self.chunk_period_s <= 0 or self.chunk_bytes <= 0:
            raise ValueError("chunk_period_s and chunk_bytes must be > 0")
        if not 0 <= self.png_level <= 9:
            raise ValueError(f"png_level {self.png_level} not in 0..9")


def encode_png(rgb: NDArray[np.uint8], level: int = 1) -> bytes:
    """An (H, W, 3) RGB frame as PNG bytes (lossless)."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_PNG_COMPRESSION, level])
    if not ok:
        raise FlightLogError(f"PNG encoding failed for a frame of shape {rgb.shape}")
    return bytes(buf.tobytes())


class McapFlightWriter:
    """The MCAP file of one flight; single-threaded (see :class:`FlightRecorder`)."""

    def __init__(self, path: Path, params: WriterParams | None = None) -> None:
        self.path = Path(path)
        self.params = params or WriterParams()
        try:
            self._file: IO[bytes] = self.path.open("xb")  # never overwrite a log
        except FileExistsError:
            raise FlightLogError(f"{self.path} exists already: choose another log folder "
                                 "(a flight log is never overwritten)") from None
        except OSError as exc:
            raise FlightLogError(f"cannot create flight log {self.path}: {exc}") from None
        self._mcap = Writer(self._file, chunk_size=self.params.chunk_bytes,
                            compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"redline companion; {s.FORMAT} {s.FORMAT_VERSION}")
        self._channels: dict[str, int] = {}
        for topic, sch in s.SCHEMAS.items():
            sid = self._mcap.register_schema(sch["title"], "jsonschema", s.dumps(sch).encode())
            self._channels[topic] = self._mcap.register_channel(topic, "json", sid)
        self._flushed_t: float | None = None
        self.flushed_wall_s = time.monotonic()  # when a chunk was last closed
        self._open = True

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._mcap.add_metadata(name, data)
        self._file.flush()

    def _add(self, topic: str, time_ns: int, seq: int, payload: dict[str, Any]) -> None:
        self._mcap.add_message(self._channels[topic], log_time=time_ns, publish_time=time_ns,
                               data=s.dumps(payload).encode(), sequence=seq & 0xFFFFFFFF)

    def frame(self, call: int, t_s: float, capture_s: float | None, arrival_s: float | None,
              rgb: NDArray[np.uint8], time_ns: int, stamp_ns: int) -> None:
        png = encode_png(rgb, self.params.png_level)
        self._add(s.TOPIC_IMAGE, time_ns, call, s.image_message(
            call, t_s, capture_s, arrival_s, png, int(rgb.shape[1]), int(rgb.shape[0]),
            stamp_ns))

    def ips(self, call: int, t_s: float, result: dict[str, Any], time_ns: int) -> None:
        self._add(s.TOPIC_IPS, time_ns, call, {"call": call, "t_s": t_s, **result})
        self._maybe_flush(t_s)  # after the result: a chunk never splits a frame from it

    def step(self, call: int, t_s: float, telemetry: Telemetry, decision: Decision,
             time_ns: int) -> None:
        self._mcap.add_message(self._channels[s.TOPIC_STEP], log_time=time_ns,
                               publish_time=time_ns, sequence=call & 0xFFFFFFFF,
                               data=s.step_json_text(call, t_s, telemetry, decision).encode())
        self._maybe_flush(t_s)

    def log_line(self, time_ns: int, level: int, message: str, name: str, file: str,
                 line: int) -> None:
        self._add(s.TOPIC_LOG, time_ns, 0, s.log_message(time_ns, level, message, name, file,
                                                         line))

    def _maybe_flush(self, t_s: float) -> None:
        if self._flushed_t is None:
            self._flushed_t = t_s
        elif t_s - self._flushed_t >= self.params.chunk_period_s:
            self.flush()
            self._flushed_t = t_s

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the operating system."""
        self._mcap.flush()  # type: ignore[no-untyped-call]
        if self.params.fsync:
            os.fsync(self._file.fileno())
        self.flushed_wall_s = time.monotonic()

    def close(self) -> None:
        """Write the summary (indexes, statistics) and close the file."""
        if self._open:
            self._open = False
            self._mcap.finish()  # type: ignore[no-untyped-call]
            self._file.flush()
            if self.params.fsync:
                os.fsync(self._file.fileno())
            self._file.close()


_STOP = object()


class FlightRecorder:
    """Records one flight into an MCAP file; thread-safe in background mode.

    ``background=False`` (lockstep) writes in the caller's thread, in call order.
    ``background=True`` (real time) queues records for a writer thread; the order of the
    calls is kept (one queue), and a full queue drops records with an error logged once (the
    log then cannot be replayed past that point, and says so in its outcome).
    """

    def __init__(self, path: Path, *, background: bool, params: WriterParams | None = None) -> None:
        self.path = Path(path)
        self.params = params or WriterParams()
        self._writer = McapFlightWriter(self.path, self.params)
        self._lock = threading.Lock()
        self._background = background
        self._queue: queue.Queue[Any] = queue.Queue(self.params.queue_max)
        self._thread: threading.Thread | None = None
        self._failed: str | None = None
        self.dropped = 0
        if background:
            self._thread = threading.Thread(target=self._loop, name="flight-log", daemon=True)
            self._thread.start()

    @property
    def failed(self) -> str | None:
        """Why recording stopped early, if it did."""
        return self._failed

    def _submit(self, fn: Callable[..., None], *args: Any) -> None:
        if self._failed is not None:
            return
        if not self._background:
            with self._lock:
                self._run(fn, args)
            return
        try:
            self._queue.put_nowait((fn, args))
        except queue.Full:
            self.dropped += 1
            if self.dropped == 1:
                log.error("flight log %s: writer cannot keep up; records dropped (the log "
                          "will not replay past this point)", self.path)

    def _run(self, fn: Callable[..., None], args: tuple[Any, ...]) -> None:
        try:
            fn(*args)
        except Exception as exc:  # disk full, I/O error: stop recording, keep flying
            self._failed = f"{type(exc).__name__}: {exc}"
            log.error("flight log %s: recording stopped: %s", self.path, self._failed)

    def _loop(self) -> None:
        """Write queued records; close a chunk once a second even if the flight clock stalls."""
        while True:
            try:
                item = self._queue.get(timeout=self.params.chunk_period_s)
            except queue.Empty:
                item = None
            if item is _STOP:
                return
            if item is not None and self._failed is None:
                self._run(*item)
            stale = time.monotonic() - self._writer.flushed_wall_s >= self.params.chunk_period_s
            if stale and self._failed is None:
                self._run(self._writer.flush, ())

    # -- records -------------------------------------------------------------------------

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._submit(self._writer.metadata, name, dict(data))

    def frame(self, call: int, t_s: float, capture_s: float | None, arrival_s: float | None,
              rgb: NDArray[np.uint8], time_ns: int, stamp_ns: int) -> None:
        frame = np.array(rgb, copy=True) if self._background else rgb  # the source may reuse it
        self._submit(self._writer.frame, call, t_s, capture_s, arrival_s, frame, time_ns,
                     stamp_ns)

    def ips(self, call: int, t_s: float, result: dict[str, Any], time_ns: int) -> None:
        self._submit(self._writer.ips, call, t_s, result, time_ns)

    def step(self, call: int, t_s: float, telemetry: Telemetry, decision: Decision,
             time_ns: int) -> None:
        self._submit(self._writer.step, call, t_s, telemetry, decision, time_ns)

    def log_line(self, time_ns: int, level: int, message: str, name: str, file: str,
                 line: int) -> None:
        self._submit(self._writer.log_line, time_ns, level, message, name, file, line)

    def close(self, outcome: dict[str, Any] | None = None) -> None:
        """Write the outcome (if given), finish the file and stop the writer thread."""
        if outcome is not None:
            if self.dropped:
                outcome = {**outcome, "flight_log_dropped_records": self.dropped}
            self.metadata(s.META_OUTCOME, {"summary": s.dumps(outcome)})
        if self._thread is not None:
            self._queue.put(_STOP)
            self._thread.join(timeout=30.0)
            self._thread = None
        with self._lock:
            if self._failed is None:
                self._run(self._writer.close, ())
            else:
                with contextlib.suppress(Exception):
                    self._writer.close()
        log.info("flight log written: %s (%.1f kB)", self.path,
                 self.path.stat().st_size / 1e3 if self.path.exists() else 0.0)


class TlogWriter:
    """A MAVLink telemetry log: per packet an 8-byte big-endian microsecond Unix time, then
    the packet as on the wire (what MAVProxy writes and mavlogdump.py / MAVExplorer read)."""

    def __init__(self, path: Path, clock_us: Callable[[], int] | None = None) -> None:
        self.path = Path(path)
        self._clock_us = clock_us or (lambda: time.time_ns() // 1000)
        try:
            self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL
                                           | os.O_APPEND, 0o644)
        except FileExistsError:
            raise FlightLogError(f"{self.path} exists already: choose another log "
                                 "folder") from None
        except OSError as exc:
            raise FlightLogError(f"cannot create MAVLink log {self.path}: {exc}") from None
        self._lock = threading.Lock()
        self.packets = 0

    def write_packet(self, packet: bytes) -> None:
        """Append one MAVLink packet (thread-safe; never raises)."""
        with self._lock:
            if self._fd is None:
                return
            try:
                os.write(self._fd, struct.pack(">Q", self._clock_us()) + packet)
                self.packets += 1
            except OSError as exc:
                log.error("MAVLink log %s: writing stopped: %s", self.path, exc)
                os.close(self._fd)
                self._fd = None

    def close(self) -> None:
        with self._lock:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None
