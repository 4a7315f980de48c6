"""Connection strings are checked before anything opens: each mistake gets its own sentence."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.adapters.connection import (
    Connection,
    ConnectionStringError,
    openable_connection,
    parse_connection,
)
from companion.cli import main


@pytest.mark.parametrize(("text", "expected"), [
    ("udpin:0.0.0.0:14540", Connection("udpin:0.0.0.0:14540", "udpin", "0.0.0.0", 14540)),
    ("udpin:0.0.0.0:0", Connection("udpin:0.0.0.0:0", "udpin", "0.0.0.0", 0)),
    ("tcp:127.0.0.1:5760", Connection("tcp:127.0.0.1:5760", "tcp", "127.0.0.1", 5760)),
    ("tcpout://127.0.0.1:5760", Connection("tcpout://127.0.0.1:5760", "tcp", "127.0.0.1", 5760)),
    ("/dev/ttyAMA0,921600", Connection("/dev/ttyAMA0,921600", "serial", device="/dev/ttyAMA0",
                                       baud=921600)),
    ("/dev/ttyUSB0", Connection("/dev/ttyUSB0", "serial", device="/dev/ttyUSB0", baud=57600)),
    ("serial:///dev/ttyUSB0:115200", Connection("/dev/ttyUSB0,115200", "serial",
                                                device="/dev/ttyUSB0", baud=115200)),
])
def test_the_forms_users_type(text: str, expected: Connection) -> None:
    assert parse_connection(text) == expected


@pytest.mark.parametrize(("text", "message"), [
    ("udpin:0.0.0.0:99999", "port 99999 is not in 0..65535"),
    ("tcp:127.0.0.1:99999", "port 99999 is not in 1..65535"),
    ("udpout:127.0.0.1:0", "port 0 is not in 1..65535"),
    ("tcpin:0.0.0.0:http", "port 'http' is not a number"),
    ("udp:nonsense", "want udp:HOST:PORT"),
    ("/dev/ttyUSB0,fast", "baud rate 'fast' is not a number"),
    ("/dev/ttyUSB0,-9600", "baud rate -9600 must be positive"),
    ("http://example.com", "MAVSDK knows udpin://"),
    ("bogus", "is not a MAVLink connection; give one of udpin:H:P"),
])
def test_each_mistake_is_named(text: str, message: str) -> None:
    with pytest.raises(ConnectionStringError, match=message):
        parse_connection(text)


def test_a_regular_file_is_not_a_serial_port(tmp_path: Path) -> None:
    path = tmp_path / "not-a-tty"
    path.write_text("")
    with pytest.raises(ConnectionStringError, match="is not a serial device"):
        openable_connection(f"{path},57600")
    with pytest.raises(ConnectionStringError, match="no serial device"):
        openable_connection(str(tmp_path / "missing"))
    assert openable_connection("/dev/null").kind == "serial"  # a character device


def test_companion_run_refuses_a_bad_connection_as_a_usage_error(
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["run", "--connect", "udpin:0.0.0.0:99999", "--no-log"])
    assert stopped.value.code == 2
    assert ("argument --connect: 'udpin:0.0.0.0:99999': port 99999 is not in 0..65535"
            in capsys.readouterr().err)
