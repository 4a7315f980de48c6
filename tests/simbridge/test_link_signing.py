"""A signing MavlinkLink on a real UDP socket: what it sends is signed, what is not signed with
its key is refused, counted and logged with its sender (the key files are tested with the
companion's twin in tests/companion/test_signing.py)."""

from __future__ import annotations

import logging
import socket
import time

import pytest
from pymavlink.dialects.v20 import all as mav

from redline_mavlink.signing import signing_timestamp
from simbridge.mavlink.link import MavlinkLink
from tests.support.ports import free_port

KEY = bytes(range(1, 33))


def _client(key: bytes | None) -> mav.MAVLink:
    client = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    client.robust_parsing = True
    if key is not None:
        client.signing.secret_key, client.signing.sign_outgoing = key, True
        client.signing.timestamp = signing_timestamp(time.time())
    return client


@pytest.mark.realtime
def test_a_signing_link_refuses_what_is_not_signed_with_its_key(
        caplog: pytest.LogCaptureFixture) -> None:
    port = free_port(socket.SOCK_DGRAM)
    link = MavlinkLink(f"udpin:127.0.0.1:{port}", sysid=1, signing_key=KEY, link_id=3)
    arm = mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    unknown = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(_client(KEY))
    unknown = unknown[:7] + b"\x39\x30\x00" + unknown[10:]  # msgid 12345, none of the dialect's
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, caplog.at_level(
                logging.WARNING):
            for packet in (arm.pack(_client(None)), arm.pack(_client(bytes(32 * [7]))), unknown,
                           arm.pack(_client(KEY))):
                s.sendto(packet, ("127.0.0.1", port))
            time.sleep(0.05)
            msgs = link.poll()
            link.send(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3), compid=1)
            reply = _client(KEY).parse_buffer(s.recvfrom(300)[0]) or []
        assert [m.get_type() for m in msgs] == ["COMMAND_LONG"]  # only the signed one
        assert link.stats.refused == 3 and link.stats.corrupt == 0
        assert "refused unsigned COMMAND_LONG from 255/190" in caplog.text  # the first, logged
        assert [(m.get_type(), m.get_signed(), m.get_link_id()) for m in reply] == [
            ("HEARTBEAT", True, 3)]
    finally:
        link.close()
