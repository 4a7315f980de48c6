"""A Foxglove WebSocket client, as the Foxglove app is one: it subscribes to every channel the
server advertises and collects the messages (Foxglove's ws-protocol: JSON text frames for
control, binary frames ``0x01 | subscription id u32 | log time u64 | payload`` for messages)."""

from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass, field
from typing import Any

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
_MESSAGE_DATA = 0x01


@dataclass
class Received:
    """What the client got: the channels advertised and each topic's messages (log time, data)."""

    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)


def subscribe_all(url: str, seconds: float, stop_when: Any = None) -> Received:
    """Connect to ``url``, subscribe to every advertised channel and collect for ``seconds``,
    or until ``stop_when()`` is true or the server closes the connection."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    got = Received()
    topics: dict[int, str] = {}  # by subscription id
    deadline = time.monotonic() + seconds
    with connect(url, subprotocols=list(SUBPROTOCOLS), max_size=16 << 20) as ws:
        while time.monotonic() < deadline and not (stop_when and stop_when()):
            try:
                frame = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except ConnectionClosed:
                break
            if isinstance(frame, str):
                message = json.loads(frame)
                if message.get("op") == "advertise":
                    subs = []
                    for channel in message["channels"]:
                        got.channels[channel["id"]] = channel
                        sub_id = len(topics) + 1
                        topics[sub_id] = channel["topic"]
                        subs.append({"id": sub_id, "channelId": channel["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame and frame[0] == _MESSAGE_DATA:
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                got.messages.setdefault(topics[sub_id], []).append((log_time, frame[13:]))
    return got
