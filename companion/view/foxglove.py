"""The flight live in Foxglove (``companion run --foxglove [PORT]``): the Foxglove SDK's
WebSocket server publishing the flight log's channels, with the log's schemas and messages.

The topics, schemas and messages are the flight log's (companion/flightlog/schema.py):
``/camera/image`` (foxglove.CompressedImage, PNG), ``/companion/ips``, ``/companion/step`` and
``/log`` (foxglove.Log), so a Foxglove layout made for a recorded flight shows a live one. The
SDK is the optional extra ``redline[foxglove]``; it is imported only when asked for.

A publisher thread drains the feed's queue of every call (companion/view/live.py): the flight
loop only appends to it. The PNGs and JSON are made in that thread, and the SDK sends from
its own (docs/design.md, "Live views").
"""

from __future__ import annotations

import collections
import logging
import threading
from dataclasses import dataclass
from typing import Any

from companion.flightlog import schema as s
from companion.flightlog.recording import RecorderLogHandler
from companion.flightlog.writer import encode_png
from companion.view.live import FrameRecord, LiveFeed, Record, StepRecord
from redline_mavlink.hosts import is_wildcard, wildcard_warning

log = logging.getLogger(__name__)

DEFAULT_PORT = 8765  # the Foxglove app's default connection, ws://localhost:8765


class FoxgloveMissingError(RuntimeError):
    """The Foxglove SDK is not installed."""


@dataclass(frozen=True)
class FoxgloveParams:
    """How the publisher drains the feed."""

    period_s: float = 0.02  # drain the queue every 20 ms (ours: under a 30 Hz frame period)
    png_level: int = 1  # the flight log's PNG level (companion/flightlog/writer.py)


class FoxgloveLive:
    """A Foxglove WebSocket server publishing one flight's :class:`LiveFeed`."""

    def __init__(self, feed: LiveFeed, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 params: FoxgloveParams | None = None) -> None:
        try:
            import foxglove
        except ImportError:
            raise FoxgloveMissingError("--foxglove needs the Foxglove SDK: pip install "
                                  "'redline[foxglove]' (the foxglove-sdk package)") from None
        self.params = params or FoxgloveParams()
        self._context = foxglove.Context()
        self._server = foxglove.start_server(name="redline companion", host=host, port=port,
                                             context=self._context)
        self.host = host
        self._channels = {
            topic: foxglove.Channel(topic, context=self._context, message_encoding="json",
                                    schema=foxglove.Schema(name=schema["title"],
                                                           encoding="jsonschema",
                                                           data=s.dumps(schema).encode()))
            for topic, schema in s.SCHEMAS.items()}
        self._records = feed.subscribe()
        self._lines: collections.deque[dict[str, Any]] = collections.deque(maxlen=1000)
        self._handler = RecorderLogHandler(self)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="foxglove", daemon=True)
        self.published = 0
        if is_wildcard(host):
            log.warning("%s", wildcard_warning(f"the Foxglove server {self.url}"))

    @property
    def port(self) -> int:
        return int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def start(self) -> FoxgloveLive:
        logging.getLogger("companion").addHandler(self._handler)
        self._thread.start()
        log.info("Foxglove: open connection %s (Foxglove WebSocket)", self.url)
        return self

    def close(self) -> None:
        """Publish what is queued, then stop the server."""
        logging.getLogger("companion").removeHandler(self._handler)
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._server.stop()

    def log_line(self, time_ns: int, level: int, message: str, name: str, file: str,
                 line: int) -> None:
        """A log line for ``/log``, queued (from the logging thread: the flight loop, too)."""
        self._lines.append(s.log_message(time_ns, level, message, name, file, line))

    def _loop(self) -> None:
        while not self._stop.wait(self.params.period_s):
            self._drain()
        self._drain()

    def _drain(self) -> None:
        records, lines = self._records, self._lines
        while records:
            self._publish(records.popleft())
        while lines:
            line = lines.popleft()
            stamp = line["timestamp"]
            self._channels[s.TOPIC_LOG].log(
                line, log_time=stamp["sec"] * 1_000_000_000 + stamp["nsec"])

    def _publish(self, record: Record) -> None:
        if isinstance(record, StepRecord):
            text = s.step_json_text(record.call, record.t_s, record.telemetry, record.decision)
            self._channels[s.TOPIC_STEP].log(text.encode(), log_time=record.time_ns)
        else:
            self._publish_frame(record)
        self.published += 1

    def _publish_frame(self, record: FrameRecord) -> None:
        rgb, t = record.rgb, record.t_s
        png = encode_png(rgb, self.params.png_level)
        self._channels[s.TOPIC_IMAGE].log(
            s.image_message(record.call, t, None, t, png, int(rgb.shape[1]), int(rgb.shape[0]),
                            record.time_ns), log_time=record.time_ns)
        ips = (s.ips_to_json(record.result) if record.result is not None
               else s.ips_error_json(record.error or "rejected"))
        self._channels[s.TOPIC_IPS].log({"call": record.call, "t_s": t, **ips},
                                        log_time=record.time_ns)
