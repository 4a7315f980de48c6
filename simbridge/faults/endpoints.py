"""The two ends of ``simbridge proxy``: raw MAVLink bytes over UDP or TCP, in pymavlink's
connection-string words (docs/mavlink.md, "Connection strings"), never decoded or re-encoded.

``udpin:H:P`` binds H:P and answers whoever sent last; ``udpout:H:P`` sends to H:P and takes
replies; ``tcpin:H:P`` serves one TCP client at a time (a new one replaces the old); ``tcp:H:P``
connects, and reconnects when the other side goes away. A UDP datagram is one piece for the
fault stage; a TCP stream is cut into MAVLink frames (:class:`MavlinkFramer`).
"""

from __future__ import annotations

import contextlib
import logging
import socket

from redline_mavlink.hosts import listens_everywhere, wildcard_warning
from simbridge.faults.framing import MavlinkFramer

log = logging.getLogger(__name__)

KINDS = ("udpin", "udpout", "tcpin", "tcp")
_RECV_CHUNK = 65536  # bytes per read; a UDP datagram fits
_TCP_SEND_TIMEOUT_S = 0.5  # ours: a TCP peer that reads nothing for this long is dropped
_TCP_RETRY_S = 0.5  # ours: pause between connection attempts of a tcp: end


class EndpointError(RuntimeError):
    """An end that cannot be opened (a taken port, an unknown host)."""


class Endpoint:
    """One end of the proxy; :meth:`sockets` are the ones to wait on, :meth:`read` the pieces
    a readable one brought, :meth:`send` writes one piece (False: nobody to send it to)."""

    def __init__(self, conn: str) -> None:
        self.name = conn
        kind, _, rest = conn.partition(":")
        host, _, port = rest.rpartition(":")
        if kind not in KINDS or not host or not port.isdigit():
            raise EndpointError(f"{conn!r}: want one of {', '.join(KINDS)} as KIND:HOST:PORT")
        self.kind, self.address = kind, (host, int(port))
        self._framer = MavlinkFramer()
        self._peer: tuple[str, int] | None = self.address if kind == "udpout" else None
        self._client: socket.socket | None = None  # the TCP connection, either kind
        self._next_try_s = 0.0
        try:
            self._sock = self._open()
        except OSError as exc:
            raise EndpointError(f"cannot open {conn!r}: {exc.strerror or exc}") from exc

    def _open(self) -> socket.socket | None:
        if listens_everywhere(self.name):
            log.warning("%s", wildcard_warning(self.name))
        if self.kind == "tcp":
            return None
        if self.kind == "tcpin":
            sock = socket.create_server(self.address)
            log.info("%s: listening on %s:%d", self.name, *sock.getsockname()[:2])
            return sock
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        if self.kind == "udpin":
            sock.bind(self.address)
            log.info("%s: listening on %s:%d", self.name, *sock.getsockname()[:2])
        else:  # connected: bound to the route's own address (127.0.0.1 for this machine)
            sock.connect(self.address)
        return sock

    @property
    def port(self) -> int:
        """The local port a udpin or tcpin end listens on (the one picked, for port 0)."""
        if self._sock is None or self.kind not in ("udpin", "tcpin"):
            raise EndpointError(f"{self.name} listens on no local port")
        return int(self._sock.getsockname()[1])

    def sockets(self, now_s: float) -> list[socket.socket]:
        """The sockets to wait on now (a ``tcp:`` end tries to connect first, when due)."""
        if self.kind == "tcp" and self._client is None and now_s >= self._next_try_s:
            self._connect(now_s)
        return [s for s in (self._sock, self._client) if s is not None]

    def read(self, sock: socket.socket) -> list[bytes]:
        """The pieces ``sock`` (readable) brought: datagrams, or whole TCP frames."""
        if sock is self._sock and self.kind == "tcpin":
            self._accept()
            return []
        if self.kind in ("udpin", "udpout"):
            try:
                data, addr = sock.recvfrom(_RECV_CHUNK)
            except OSError as exc:  # udpout: nobody listens there (yet)
                log.debug("%s: receive failed: %s", self.name, exc)
                return []
            if self.kind == "udpin":
                self._peer = addr
            return [data]
        try:
            data = sock.recv(_RECV_CHUNK)
        except OSError as exc:
            self._drop(f"receive failed ({exc.strerror})")
            return []
        if not data:
            self._drop("closed the connection")
            return []
        return self._framer.feed(data)

    def send(self, data: bytes) -> bool:
        """Write one piece; False when there is nobody to send it to or the write failed."""
        if self.kind in ("udpin", "udpout"):
            if self._peer is None or self._sock is None:
                return False
            try:
                self._sock.sendto(data, self._peer)
            except OSError as exc:
                log.debug("%s: send failed: %s", self.name, exc)
                return False
            return True
        if self._client is None:
            return False
        try:
            self._client.sendall(data)
        except OSError as exc:
            self._drop(f"send failed ({exc.strerror or 'timed out'})")
            return False
        return True

    def close(self) -> None:
        for s in (self._client, self._sock):
            if s is not None:
                s.close()

    def _accept(self) -> None:
        assert self._sock is not None
        client, addr = self._sock.accept()
        if self._client is not None:
            self._drop("replaced by a new client")
        client.settimeout(_TCP_SEND_TIMEOUT_S)
        self._client = client
        log.info("%s: client %s:%d connected", self.name, *addr[:2])

    def _connect(self, now_s: float) -> None:
        self._next_try_s = now_s + _TCP_RETRY_S
        try:
            client = socket.create_connection(self.address, timeout=_TCP_RETRY_S)
        except OSError as exc:
            log.debug("%s: cannot connect yet: %s", self.name, exc)
            return
        client.settimeout(_TCP_SEND_TIMEOUT_S)
        self._client = client
        log.info("%s: connected", self.name)

    def _drop(self, why: str) -> None:
        log.info("%s: peer %s", self.name, why)
        if self._client is not None:
            with contextlib.suppress(OSError):
                self._client.close()
        self._client = None
        self._framer = MavlinkFramer()
        self._next_try_s = 0.0  # a tcp: end tries again at once
