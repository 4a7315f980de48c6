"""MAVLink connection strings, read and checked before anything is opened.

The forms are pymavlink's (docs/mavlink.md, "Connection strings"): ``udpin:HOST:PORT`` listens,
``udpout:HOST:PORT`` sends first, ``udp:HOST:PORT`` is ``udpin``, ``tcp:HOST:PORT`` connects,
``tcpin:HOST:PORT`` serves, and ``DEVICE[,BAUD]`` is a serial port. MAVSDK URLs
(``udpin://0.0.0.0:14540``) are read for the MAVSDK driver. A bad one is a
:class:`ConnectionStringError` saying what is wrong, before any socket is opened;
:meth:`Connection.check_device` also refuses a serial port that is not a character device.
"""

from __future__ import annotations

import stat
from dataclasses import dataclass
from pathlib import Path

NETWORK_KINDS = ("udpin", "udpout", "udp", "tcp", "tcpin")
DEFAULT_BAUD = 57600  # pymavlink's and MAVSDK's default for a serial port
FORMS = ("udpin:H:P (e.g. udpin:127.0.0.1:14540), udpout:H:P, tcp:H:P (e.g. tcp:127.0.0.1:5760), "
         "tcpin:H:P, a serial device such as /dev/ttyAMA0,921600, or a MAVSDK URL such as "
         "udpin://0.0.0.0:14540")


class ConnectionStringError(ValueError):
    """A connection string that names no MAVLink endpoint this machine can open."""


@dataclass(frozen=True)
class Connection:
    """One endpoint: a network one (``kind``, ``host``, ``port``) or a serial port."""

    text: str  # as the user gave it
    kind: str  # one of NETWORK_KINDS, or "serial"
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    @property
    def pymavlink_device(self) -> str:
        """What ``mavutil.mavlink_connection`` opens (with :attr:`baud` for a serial port)."""
        return self.device if self.kind == "serial" else f"{self.kind}:{self.host}:{self.port}"

    def check_device(self) -> None:
        """For a serial port: raise unless :attr:`device` is a character device (COMn: pass)."""
        if self.kind != "serial" or self.device.upper().startswith("COM"):
            return
        try:
            mode = Path(self.device).stat().st_mode
        except OSError as exc:
            raise ConnectionStringError(f"{self.text!r}: no serial device {self.device} "
                                        f"({exc.strerror})") from None
        if not stat.S_ISCHR(mode):
            raise ConnectionStringError(f"{self.text!r}: {self.device} is not a serial device "
                                        "(a character device such as /dev/ttyAMA0)")

    @property
    def mavsdk_url(self) -> str:
        """The same endpoint as a MAVSDK connection URL."""
        if self.kind == "serial":
            return f"serial://{self.device}:{self.baud}"
        scheme = {"udp": "udpin", "tcp": "tcpout"}.get(self.kind, self.kind)
        return f"{scheme}://{self.host}:{self.port}"


def parse_connection(text: str) -> Connection:
    """``text`` read as a pymavlink connection string or a MAVSDK URL."""
    text = text.strip()
    if "://" in text:
        return _mavsdk(text)
    kind, sep, rest = text.partition(":")
    if sep and kind in NETWORK_KINDS:
        return _network(text, kind, rest)
    if text.startswith("/") or text.upper().startswith("COM"):
        return _serial(text)
    raise ConnectionStringError(f"{text!r} is not a MAVLink connection; give one of {FORMS}")


def openable_connection(text: str) -> Connection:
    """:func:`parse_connection`, and for a serial port :meth:`Connection.check_device`."""
    connection = parse_connection(text)
    connection.check_device()
    return connection


def _network(text: str, kind: str, rest: str) -> Connection:
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host:
        raise ConnectionStringError(f"{text!r}: want {kind}:HOST:PORT, e.g. {kind}:127.0.0.1:14540")
    try:
        port = int(port_text)
    except ValueError:
        raise ConnectionStringError(f"{text!r}: port {port_text!r} is not a number") from None
    listening = kind in ("udpin", "udp", "tcpin")
    if not (0 if listening else 1) <= port <= 65535:
        raise ConnectionStringError(f"{text!r}: port {port} is not in "
                                    f"{0 if listening else 1}..65535")
    return Connection(text, kind, host=host, port=port)


def _serial(text: str) -> Connection:
    device, sep, baud_text = text.partition(",")
    baud = DEFAULT_BAUD
    if sep:
        try:
            baud = int(baud_text)
        except ValueError:
            raise ConnectionStringError(f"{text!r}: baud rate {baud_text!r} is not a number "
                                        "(e.g. /dev/ttyAMA0,921600)") from None
        if baud <= 0:
            raise ConnectionStringError(f"{text!r}: baud rate {baud} must be positive")
    return Connection(text, "serial", device=device, baud=baud)


def _mavsdk(text: str) -> Connection:
    scheme, _, rest = text.partition("://")
    if scheme == "serial":
        device, sep, baud = rest.rpartition(":")
        return _serial(f"{device},{baud}" if sep else rest)
    kinds = {"udpin": "udpin", "udpout": "udpout", "tcpin": "tcpin", "tcpout": "tcp"}
    if scheme not in kinds:
        raise ConnectionStringError(f"{text!r}: MAVSDK knows udpin://, udpout://, tcpin://, "
                                    "tcpout:// and serial://")
    return _network(text, kinds[scheme], rest)
