"""A MAVLink link without a socket, for simbridge's personas and camera bridge in process.

Everything crosses real MAVLink 2 packing and parsing: :meth:`LoopbackLink.inject` packs a
message as its sender would and queues what parses back for :meth:`~LoopbackLink.poll`;
:meth:`~LoopbackLink.send` packs what the code under test sends (as its system id and the given
component) and keeps what parses back in :attr:`~LoopbackLink.sent`.
"""

from __future__ import annotations

from typing import TypeAlias

from pymavlink.dialects.v20 import all as mav

Message: TypeAlias = mav.MAVLink_message  # Any to mypy: pymavlink ships no types


class LoopbackLink:
    """See the module docstring. ``peer``: the (system, component) ids :meth:`inject` sends
    from unless told otherwise; ``sysid``: the system id the code under test sends as."""

    def __init__(self, name: str = "fake", profile: str = "onboard",
                 peer: tuple[int, int] = (255, 190), sysid: int = 1) -> None:
        self.name, self.profile = name, profile
        self.peer = peer
        self._peer_mav = mav.MAVLink(None)
        self._own_mav = mav.MAVLink(None, srcSystem=sysid)
        self._rx = mav.MAVLink(None)
        self._rx.robust_parsing = True
        self._tx = mav.MAVLink(None)
        self.inbox: list[Message] = []
        self.sent: list[Message] = []

    @property
    def sysid(self) -> int:
        return int(self._own_mav.srcSystem)

    def set_sysid(self, sysid: int) -> None:
        self._own_mav.srcSystem = sysid

    def inject(self, msg: Message, src: tuple[int, int] | None = None) -> None:
        """Queue ``msg`` as if it arrived from ``src`` (default: ``peer``)."""
        self._peer_mav.srcSystem, self._peer_mav.srcComponent = src or self.peer
        buf = msg.pack(self._peer_mav)
        self._peer_mav.seq = (self._peer_mav.seq + 1) % 256
        parsed = self._rx.parse_buffer(buf)
        assert parsed and len(parsed) == 1, f"{msg} did not parse back"
        self.inbox.extend(parsed)

    def poll(self) -> list[Message]:
        out, self.inbox = self.inbox, []
        return out

    def send(self, msg: Message, compid: int) -> None:
        self._own_mav.srcComponent = compid
        self.sent.extend(self._tx.parse_buffer(msg.pack(self._own_mav)) or [])

    def send_raw(self, buf: bytes) -> None:
        self.sent.extend(self._tx.parse_buffer(buf) or [])

    def close(self) -> None:
        pass

    def take(self, kind: str) -> list[Message]:
        """Sent messages of one type, forgetting everything sent so far."""
        out = [m for m in self.sent if m.get_type() == kind]
        self.sent = []
        return out
