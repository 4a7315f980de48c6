"""simbridge's ArduPilot Copter persona in its own process on tcp, flown by a pymavlink client the
way ArduPilot wants: request streams, GUIDED, arm, NAV_TAKEOFF with p7, a position target, LAND."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest
from pymavlink import mavutil

from tests.support.ports import free_port
from tests.support.processes import Serve

pytestmark = pytest.mark.realtime

GUIDED, LAND = 4, 9


@pytest.fixture
def ardupilot_port(serve: Serve) -> int:
    port = free_port()
    serve.start("--persona", "ardupilot", "--mavlink", f"tcpin:127.0.0.1:{port}", "--no-video",
                "--controller", "px4")
    return port


def _connect(port: int) -> Any:
    deadline = time.monotonic() + 10.0
    while True:  # the server needs a moment to listen
        try:
            return mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255,
                                              source_component=190, retries=0)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def _wait(conn: Any, pred: Callable[[Any], bool], timeout_s: float) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(blocking=True, timeout=0.1)
        if m is not None and pred(m):
            return m
    return None


def _command(conn: Any, cmd: int, *params: float) -> int:
    p = (list(params) + [0.0] * 7)[:7]
    conn.mav.command_long_send(1, 1, cmd, 0, *p)
    ack = _wait(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, 2.0)
    assert ack is not None, f"command {cmd} not acknowledged"
    return int(ack.result)


def _position(conn: Any) -> Any:
    m = _wait(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED", 1.0)
    assert m is not None, "no LOCAL_POSITION_NED: streams not running"
    return m


def test_pymavlink_flies_the_ardupilot_persona(ardupilot_port: int) -> None:
    conn = _connect(ardupilot_port)
    hb = conn.wait_heartbeat(timeout=5)
    assert hb is not None and hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert _wait(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED", 1.1) is None, \
        "ArduCopter streams nothing until asked"
    conn.mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_ALL, 10, 1)
    _position(conn)

    assert _command(conn, 176, 1, GUIDED) == 0
    assert _command(conn, 400, 1) == 0
    assert _command(conn, 22, 0, 0, 0, 0, 0, 0, 0.7) == 0
    assert _wait(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.z < -0.65, 5.0)
    hb = _wait(conn, lambda m: m.get_type() == "HEARTBEAT", 1.5)
    assert hb.custom_mode == GUIDED and hb.base_mode & 128

    target = (0.6, -0.3, -0.7)
    deadline = time.monotonic() + 6.0
    while True:
        conn.mav.set_position_target_local_ned_send(0, 1, 1, 1, 3576, *target,
                                                    0, 0, 0, 0, 0, 0, 0, 0)
        p = _position(conn)
        if abs(p.x - target[0]) < 0.08 and abs(p.y - target[1]) < 0.08:
            break
        assert time.monotonic() < deadline, f"target not reached: at {p}"
        time.sleep(0.1)

    assert _command(conn, 21) == 0
    assert _wait(conn, lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == LAND, 1.5)
    landed = _wait(conn, lambda m: m.get_type() == "EXTENDED_SYS_STATE"
                   and m.landed_state == mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND, 5.0)
    assert landed is not None, "no touch-down"
    p = _position(conn)
    assert (p.x, p.y) == pytest.approx(target[:2], abs=0.1)
    conn.close()
