"""Servers bind 127.0.0.1 unless told otherwise; a wildcard listening address warns."""

from __future__ import annotations

import subprocess
import sys

import pytest

from redline_mavlink.hosts import is_wildcard, listens_everywhere
from tests.support.processes import REPO


@pytest.mark.parametrize(("conn", "everywhere"), [
    ("udpin:0.0.0.0:14540", True),
    ("udp::14540", True),
    ("tcpin:[::]:5760", True),
    ("udpin:127.0.0.1:14540", False),
    ("udpout:0.0.0.0:14540", False),  # sends: binds nothing to listen on
    ("tcp:0.0.0.0:5760", False),
    ("/dev/ttyAMA0,921600", False),
])
def test_which_connections_listen_on_every_interface(conn: str, everywhere: bool) -> None:
    assert listens_everywhere(conn) is everywhere


def test_loopback_and_named_hosts_are_not_wildcards() -> None:
    assert is_wildcard("0.0.0.0") and is_wildcard("::") and is_wildcard("")
    assert not is_wildcard("127.0.0.1") and not is_wildcard("192.168.1.5")


def test_companion_listens_on_loopback_by_default() -> None:
    from companion.cli import DEFAULT_CONNECT
    assert DEFAULT_CONNECT == "udpin:127.0.0.1:14540"


@pytest.mark.realtime
@pytest.mark.parametrize("command", [
    ["-m", "companion", "run", "--connect", "udpin:0.0.0.0:0", "--connect-timeout", "0.5",
     "--no-log"],
    ["-m", "simbridge", "serve", "--bind", "0.0.0.0", "--video-port", "0", "--no-gcs",
     "--mavlink", "udpin:0.0.0.0:0", "--duration", "0.2"],
])
def test_a_wildcard_bind_warns(command: list[str]) -> None:
    done = subprocess.run([sys.executable, *command], cwd=REPO, capture_output=True, text=True,
                          timeout=60)
    assert "listens on every interface" in done.stderr, done.stderr
