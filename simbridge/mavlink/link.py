"""One MAVLink 2 link: a pymavlink connection, per-component sequence numbers, robust parsing.

Connection strings are pymavlink's (``udpout:H:P`` sends first and answers whoever replies,
``udpin:H:P`` listens, ``tcpin:H:P`` serves one TCP client at a time and accepts the next one
when it leaves, ``tcp:H:P`` connects, ``/dev/ttyUSB0,57600`` is a serial port). A ``udpout`` link
sending to this machine binds its local end to ``bind_host`` (127.0.0.1 by default) so that
nothing else can reach it; one sending elsewhere leaves the choice of address to the kernel.

Every packet the vehicle sends carries MAVLink 2 framing and the sending component's own
sequence counter (the autopilot, compid 1, and the camera, compid 100, share a link but not a
sequence). Bytes that are not MAVLink, or packets with a bad CRC, are counted and logged and
never raise: a fuzzing client cannot stop the vehicle.

With a signing key (``signing_key``; docs/mavlink.md, Signing) every packet the link packs is
signed (its own ``link_id``, the timestamp from the wall clock) and every packet it receives
must be signed with that key: unsigned ones (MAVLink 1 included), wrongly signed or replayed
ones, and messages of ids the dialect does not know (their signature cannot be checked) are
all refused, counted in :attr:`LinkStats.refused` and logged with their sender, at most every
5 s. Packets forwarded from another link (:meth:`MavlinkLink.send_raw`) keep their own
signature.

A link that follows someone else's vehicle (``simbridge camera --follow``) learns the vehicle's
system id only from its first HEARTBEAT, after the link is open (:meth:`MavlinkLink.set_sysid`),
and opens a ``tcp:`` connection (a client, e.g. to ArduPilot SITL's SERIAL1 on 5762) with
``tcp_lost_error``: the vehicle closing it raises that error instead of pymavlink's behaviour
(printing "EOF on TCP socket" on every later read).
"""

from __future__ import annotations

import contextlib
import ipaddress
import logging
import math
import socket
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import all as mavlink2

from redline_mavlink.hosts import listens_everywhere, wildcard_warning
from redline_mavlink.signing import advance_timestamp, refusal, signing_timestamp

log = logging.getLogger(__name__)

_RECV_CHUNK = 65536  # bytes asked of the transport per read; a UDP datagram fits
_REFUSED_LOG_PERIOD_S = 5.0  # ours: one warning per 5 s about refused unsigned packets


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(socket.gethostbyname(host)).is_loopback
    except (OSError, ValueError):
        return False


class LinkOpenError(RuntimeError):
    """A MAVLink link that cannot be opened: a connection string pymavlink cannot open (bad
    syntax, port in use, no such device)."""


@dataclass
class LinkStats:
    """Counters a user reads when a link misbehaves."""

    received: int = 0
    sent: int = 0
    corrupt: int = 0  # BAD_DATA packets: garbage bytes, bad CRC, bad flags
    send_errors: int = 0
    refused: int = 0  # with signing on: unsigned, wrongly signed or unknown packets


class MavlinkLink:
    """A pymavlink connection speaking MAVLink 2 as system ``sysid``.

    ``profile`` names the stream-rate table the persona applies to this link ("onboard" for an
    offboard-API link, "gcs" for a ground station), as PX4 configures each MAVLink instance.
    ``tcp_lost_error``: raised (with the reason) when the other end of a ``tcp:`` connection
    closes it or the socket fails; None: pymavlink's behaviour. ``signing_key``: sign as link
    ``link_id`` and refuse what is not signed with that key (see the module docstring).
    """

    def __init__(
        self, conn: str, sysid: int, bind_host: str = "127.0.0.1", profile: str = "onboard",
        *, tcp_lost_error: type[Exception] | None = None, signing_key: bytes | None = None,
        link_id: int = 0,
    ) -> None:
        self.name = conn
        self.profile = profile
        self._tcp_lost_error = tcp_lost_error
        self.stats = LinkStats()
        self._lock = threading.Lock()
        self._seq: dict[int, int] = {}
        udpout = conn.startswith("udpout:")
        if listens_everywhere(conn):
            log.warning("%s", wildcard_warning(f"MAVLink link {conn}"))
        try:
            self._conn: Any = mavutil.mavlink_connection(
                conn, source_system=sysid, source_component=1, input=not udpout
            )
        except Exception as exc:  # pymavlink raises whatever its parsing hits (OverflowError...)
            raise LinkOpenError(
                f"cannot open MAVLink connection {conn!r}: {exc} (expected e.g. "
                "udpout:127.0.0.1:14540, udpin:0.0.0.0:14550, tcpin:127.0.0.1:5760, "
                "/dev/ttyUSB0,57600)"
            ) from exc
        if udpout and bind_host and _is_loopback(conn.split(":")[1]):
            try:
                self._conn.port.bind((bind_host, 0))
            except OSError as exc:
                raise LinkOpenError(f"cannot bind {conn!r} to {bind_host}: {exc.strerror}") from exc
        # MAVLink 2 framing without touching pymavlink's process-wide MAVLINK20 switch.
        mav = mavlink2.MAVLink(self._conn, srcSystem=sysid, srcComponent=1)
        mav.robust_parsing = True
        self._conn.mav = mav
        self._conn.WIRE_PROTOCOL_VERSION = "2.0"
        self._conn.first_byte = False
        self._mav = mav
        self._signing = signing_key is not None
        self._refused_logged_s = -math.inf
        if signing_key is not None:
            self._conn.setup_signing(signing_key, sign_outgoing=True, link_id=link_id,
                                     initial_timestamp=signing_timestamp(time.time()))
        # A UDP datagram is whole: bytes left unparsed at its end are garbage, not the start of
        # a packet the next datagram completes (keeping them would swallow the next good one).
        self._datagrams = isinstance(self._conn, mavutil.mavudp)
        log.info("MAVLink link %s open (%s stream rates%s)", conn, profile,
                 f", signed as link {link_id}" if self._signing else "")

    def set_sysid(self, sysid: int) -> None:
        """Send as system ``sysid`` from now on."""
        if not 1 <= sysid <= 255:
            raise ValueError(f"MAVLink system id must be in 1..255, got {sysid}")
        self._mav.srcSystem = sysid

    def send(self, msg: mavlink2.MAVLink_message, compid: int) -> None:
        """Pack ``msg`` as (sysid, compid) with that component's next sequence number and send."""
        with self._lock:
            mav = self._mav
            mav.srcComponent = compid
            mav.seq = self._seq.get(compid, 0)
            self._seq[compid] = (mav.seq + 1) % 256
            if self._signing:
                advance_timestamp(mav)
            try:
                buf = msg.pack(mav)
            except Exception as exc:  # struct.error and friends: a field out of its range
                self.stats.send_errors += 1
                log.warning("link %s: cannot pack %s: %s", self.name, msg.get_type(), exc)
                return
            self._send_counted(buf)

    def send_raw(self, buf: bytes) -> None:
        """Send an already packed packet as is (forwarding another component's message)."""
        with self._lock:
            self._send_counted(buf)

    def _send_counted(self, buf: bytes) -> None:
        if self._write(buf):
            self.stats.sent += 1
        else:
            self.stats.send_errors += 1

    def _write(self, buf: bytes) -> bool:
        conn = self._conn
        if isinstance(conn, mavutil.mavtcpin):
            if conn.port is None:
                return False  # no client yet: nothing to send to
            try:
                conn.port.sendall(buf)
            except BlockingIOError:
                return False  # a client that does not read: drop, as a radio would
            except OSError as exc:
                self._drop_tcp_client(f"send failed ({exc.strerror})")
                return False
            return True
        try:
            conn.write(buf)
        except OSError as exc:
            log.debug("link %s: send error %s", self.name, exc)
            return False
        return True

    def _recv(self) -> bytes:
        conn = self._conn
        if isinstance(conn, mavutil.mavtcpin) and conn.port is not None:
            # pymavlink's tcpin never notices a client that closed; read the socket here.
            try:
                data: bytes = conn.port.recv(_RECV_CHUNK)
            except BlockingIOError:
                return b""
            except OSError as exc:
                self._drop_tcp_client(f"receive failed ({exc.strerror})")
                return b""
            if not data:
                self._drop_tcp_client("closed the connection")
            return data
        if self._tcp_lost_error is not None and isinstance(conn, mavutil.mavtcp):
            return self._recv_tcp_client(conn.port, self._tcp_lost_error)
        raw = conn.recv(_RECV_CHUNK)
        if isinstance(conn, mavutil.mavtcpin) and conn.port is not None:
            log.info("link %s: client connected", self.name)
        return raw.encode("latin-1") if isinstance(raw, str) else bytes(raw)

    def _recv_tcp_client(self, port: socket.socket, lost: type[Exception]) -> bytes:
        try:
            data = port.recv(_RECV_CHUNK)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise lost(f"MAVLink connection {self.name} failed: {exc}") from exc
        if not data:
            raise lost(f"the vehicle closed the MAVLink connection {self.name}")
        return data

    def _drop_tcp_client(self, why: str) -> None:
        conn = self._conn
        log.info("link %s: client %s; waiting for the next one", self.name, why)
        with contextlib.suppress(OSError):
            conn.port.close()
        conn.port = None
        conn.fd = conn.listen.fileno()
        self._reset_parser()

    def poll(self, max_reads: int = 64) -> list[mavlink2.MAVLink_message]:
        """Every complete message waiting on the link, without blocking; bad data counted."""
        out: list[mavlink2.MAVLink_message] = []
        for _ in range(max_reads):
            try:
                data = self._recv()
            except OSError as exc:
                log.debug("link %s: receive error %s", self.name, exc)
                break
            if not data:
                break
            out.extend(self.feed(data))
        return out

    def feed(self, data: bytes) -> list[mavlink2.MAVLink_message]:
        """Parse raw bytes received on this link (poll() calls it; tests may too)."""
        try:
            msgs: Sequence[mavlink2.MAVLink_message] = self._mav.parse_buffer(data) or []
        except Exception as exc:  # a parser bug must not stop the vehicle: drop the buffer
            self._reset_parser()
            self._count_corrupt(f"unparseable: {exc}")
            return []
        good: list[mavlink2.MAVLink_message] = []
        for m in msgs:
            kind = m.get_type()
            if kind == "BAD_DATA":
                what = refusal(m)
                if what is None:
                    self._count_corrupt(str(getattr(m, "reason", "?")))
                else:
                    self._count_refused(what)
                continue
            if self._signing and kind.startswith("UNKNOWN"):
                self._count_refused(f"{kind} (its signature cannot be checked)")
                continue
            self.stats.received += 1
            good.append(m)
        if self._datagrams and self._mav.buf_len() > 0:
            self._reset_parser()
            self._count_corrupt("truncated packet at the end of a datagram")
        return good

    def _count_corrupt(self, reason: str) -> None:
        self.stats.corrupt += 1
        n = self.stats.corrupt
        if n <= 10 or n % 100 == 0:
            log.warning("link %s: corrupt packet #%d dropped (%s)", self.name, n, reason)

    def _count_refused(self, what: str) -> None:
        self.stats.refused += 1
        if time.monotonic() - self._refused_logged_s >= _REFUSED_LOG_PERIOD_S:
            self._refused_logged_s = time.monotonic()
            log.warning("link %s: refused %s: signing is on, only packets signed with the "
                        "vehicle's key are served (%d refused so far)", self.name, what,
                        self.stats.refused)

    def _reset_parser(self) -> None:
        mav = self._mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink2.HEADER_LEN_V1 + 2

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._conn.close()
        log.info(
            "MAVLink link %s closed: %d received, %d sent, %d corrupt%s",
            self.name, self.stats.received, self.stats.sent, self.stats.corrupt,
            f", {self.stats.refused} refused (signing)" if self._signing else "",
        )
