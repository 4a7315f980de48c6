"""Reading a flight log, whole or cut short.

The MCAP file is read front to back (mcap's StreamReader, no index needed), so a log whose
writer was killed mid-flight reads up to its last complete chunk: :attr:`FlightLog.truncated`
then says where it stopped. A file that is not a flight log, or is damaged before its end,
raises :class:`FlightLogError` with the file and the reason.
"""

from __future__ import annotations

import base64
import json
import logging
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import zstandard
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader
from numpy.typing import NDArray

from companion.core.params import ParamError, PilotParams
from companion.core.types import Decision, Telemetry
from companion.flightlog import schema as s
from companion.flightlog.writer import FlightLogError

log = logging.getLogger(__name__)


def decode_png(png: bytes) -> NDArray[np.uint8]:
    """PNG bytes as an (H, W, 3) RGB frame."""
    bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
    if bgr is None or bgr.ndim != 3 or bgr.shape[2] != 3:
        raise FlightLogError("a recorded frame is not a 3-channel PNG")
    return np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)


@dataclass(frozen=True)
class FrameCall:
    """One recorded ``Pilot.on_frame(t_s, frame)``; the frame decodes on demand."""

    call: int
    t_s: float
    capture_s: float | None
    arrival_s: float | None
    png: bytes = field(repr=False)

    def rgb(self) -> NDArray[np.uint8]:
        return decode_png(self.png)


@dataclass(frozen=True)
class StepCall:
    """One recorded ``Pilot.step(t_s, telemetry)`` and the decision it returned."""

    call: int
    t_s: float
    telemetry: Telemetry
    decision: Decision
    decision_json: dict[str, Any] = field(repr=False, compare=False)


@dataclass(frozen=True)
class LogLine:
    time_ns: int
    level: int
    name: str
    message: str


Call = FrameCall | StepCall


@dataclass(frozen=True)
class FlightLog:
    """Everything one flight log holds, calls in the order the core saw them."""

    path: Path
    metadata: dict[str, dict[str, str]]  # by record name (redline.flight, redline.pilot, ...)
    params: PilotParams
    width_px: int
    height_px: int
    calls: tuple[Call, ...]
    ips: dict[int, dict[str, Any]]  # recorded IPS result by its frame's call index
    logs: tuple[LogLine, ...]
    truncated: str | None  # why reading stopped before the end of the file, if it did

    @property
    def flight(self) -> dict[str, str]:
        return self.metadata.get(s.META_FLIGHT, {})

    @property
    def frames(self) -> list[FrameCall]:
        return [c for c in self.calls if isinstance(c, FrameCall)]

    @property
    def steps(self) -> list[StepCall]:
        return [c for c in self.calls if isinstance(c, StepCall)]

    @property
    def duration_s(self) -> float:
        return self.calls[-1].t_s - self.calls[0].t_s if self.calls else 0.0

    @property
    def outcome(self) -> dict[str, Any] | None:
        text = self.metadata.get(s.META_OUTCOME, {}).get("summary")
        return json.loads(text) if text else None

    @property
    def track_csv(self) -> str | None:
        return self.metadata.get(s.META_TRACK, {}).get("csv")


def resolve_log_path(path: str | Path) -> Path:
    """The MCAP file of a log given as the file or its folder."""
    p = Path(path)
    if p.is_dir():
        p = p / s.LOG_FILE
    if not p.exists():
        raise FlightLogError(f"no flight log at {path}: expected an .mcap file or a folder "
                             f"holding {s.LOG_FILE}")
    return p


def iter_records(path: Path) -> Iterator[tuple[str, Any]]:
    """("metadata", Metadata) and (topic, decoded JSON message) in file order, then
    ("truncated", reason) if the file ends mid-record."""
    channels: dict[int, str] = {}
    with path.open("rb") as f:
        reader = StreamReader(f, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Metadata):
                    yield "metadata", record
                elif isinstance(record, Message):
                    topic = channels.get(record.channel_id)
                    if topic is not None:
                        yield topic, json.loads(record.data)
        except EndOfFile:
            yield "truncated", (f"the file ends mid-record at byte {f.tell()} (the flight was "
                                "cut short: killed or crashed)")
        except (struct.error, IndexError):
            yield "truncated", f"the file ends mid-record at byte {f.tell()}"
        except InvalidMagic:
            raise FlightLogError(f"{path} is not an MCAP file (bad magic bytes)") from None
        except (McapError, ValueError, zstandard.ZstdError) as exc:
            raise FlightLogError(f"{path} is damaged near byte {f.tell()}: {exc}") from None


def read_flight_log(path: str | Path) -> FlightLog:
    """Read a flight log (file or folder); raises :class:`FlightLogError`."""
    p = resolve_log_path(path)
    metadata: dict[str, dict[str, str]] = {}
    calls: list[Call] = []
    ips: dict[int, dict[str, Any]] = {}
    logs: list[LogLine] = []
    truncated: str | None = None
    try:
        for kind, rec in iter_records(p):
            if kind == "metadata":
                metadata[rec.name] = dict(rec.metadata)
            elif kind == s.TOPIC_IMAGE:
                calls.append(FrameCall(int(rec["call"]), float(rec["t_s"]), rec["capture_s"],
                                       rec["arrival_s"], base64.b64decode(rec["data"])))
            elif kind == s.TOPIC_IPS:
                rec.pop("t_s", None)
                ips[int(rec.pop("call"))] = rec
            elif kind == s.TOPIC_STEP:
                calls.append(StepCall(int(rec["call"]), float(rec["t_s"]),
                                      s.telemetry_from_json(rec["telemetry"]),
                                      s.decision_from_json(rec["decision"]), rec["decision"]))
            elif kind == s.TOPIC_LOG:
                logs.append(LogLine(s_to_ns(rec["timestamp"]), int(rec["level"]),
                                    str(rec["name"]), str(rec["message"])))
            elif kind == "truncated":
                truncated = rec
    except (KeyError, TypeError, ValueError) as exc:
        raise FlightLogError(f"{p}: a record does not match the flight log schema "
                             f"({type(exc).__name__}: {exc})") from None
    return _assemble(p, metadata, calls, ips, logs, truncated)


def s_to_ns(stamp: dict[str, int]) -> int:
    return int(stamp["sec"]) * 1_000_000_000 + int(stamp["nsec"])


def _assemble(p: Path, metadata: dict[str, dict[str, str]], calls: list[Call],
              ips: dict[int, dict[str, Any]], logs: list[LogLine],
              truncated: str | None) -> FlightLog:
    flight = metadata.get(s.META_FLIGHT)
    if flight is None or flight.get("format") != s.FORMAT:
        raise FlightLogError(f"{p} is an MCAP file but not a Redline flight log (no "
                             f"{s.META_FLIGHT} metadata)")
    version = int(flight.get("format_version", "0"))
    if version > s.FORMAT_VERSION:
        raise FlightLogError(f"{p} is format version {version}; this companion reads up to "
                             f"{s.FORMAT_VERSION}: update the companion")
    pilot = metadata.get(s.META_PILOT)
    if pilot is None:
        raise FlightLogError(f"{p} holds no pilot record: the flight ended (or was killed) "
                             "before the camera's first frame, so there is nothing to replay")
    try:
        params = s.params_from_json(json.loads(pilot["params"]))
        width, height = int(pilot["width_px"]), int(pilot["height_px"])
    except (KeyError, ValueError, ParamError) as exc:
        raise FlightLogError(f"{p}: the recorded parameters cannot be read: {exc}") from None
    for i, c in enumerate(calls):
        if c.call != i:  # the writer dropped records: what follows cannot be replayed
            truncated = (f"call {i} is missing (records were dropped while writing); "
                         f"read up to it")
            calls = calls[:i]
            break
    if truncated:
        log.warning("%s: %s; %d calls read (%.1f s of flight)", p, truncated, len(calls),
                    calls[-1].t_s - calls[0].t_s if calls else 0.0)
    return FlightLog(p, metadata, params, width, height, tuple(calls), ips, tuple(logs),
                     truncated)
