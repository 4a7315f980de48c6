"""The MAVSDK driver: connection strings, and the real MAVSDK 4 library on a real UDP socket
against the tiny fake vehicle of test_link_pymavlink."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from test_link_pymavlink import FakeVehicle, M, _free_udp_port

from companion.adapters.links import make_link
from companion.adapters.mavsdk_link import MavsdkLink, mavsdk_url
from companion.adapters.vehicle_link import AutopilotKind, LinkError, NoHeartbeat
from companion.core.types import Setpoint


@pytest.mark.parametrize(("given", "url"), [
    ("udpin:0.0.0.0:14540", "udpin://0.0.0.0:14540"),  # MAVLINK.md: not "udpin://:14540"
    ("udpout:192.168.1.5:14550", "udpout://192.168.1.5:14550"),
    ("tcp:127.0.0.1:5760", "tcpout://127.0.0.1:5760"),
    ("tcpin:0.0.0.0:5760", "tcpin://0.0.0.0:5760"),
    ("/dev/ttyUSB0,57600", "serial:///dev/ttyUSB0:57600"),
    ("udpin://0.0.0.0:14540", "udpin://0.0.0.0:14540"),
])
def test_pymavlink_strings_become_mavsdk_urls(given: str, url: str) -> None:
    assert mavsdk_url(given) == url


def test_an_unusable_string_says_which_forms_work() -> None:
    with pytest.raises(LinkError, match="udpin:H:P"):
        mavsdk_url("bogus")


def test_no_heartbeat_names_the_url() -> None:
    conn = f"udpin:127.0.0.1:{_free_udp_port()}"
    with pytest.raises(NoHeartbeat, match=f"udpin://127.0.0.1:{conn.rsplit(':', 1)[1]}"):
        make_link("mavsdk", conn).connect(0.5)


@pytest.fixture
def vehicle_and_link() -> Iterator[tuple[FakeVehicle, MavsdkLink]]:
    port = _free_udp_port()
    link = MavsdkLink(f"udpin:127.0.0.1:{port}")
    vehicle = FakeVehicle(port).start()
    try:
        yield vehicle, link
    finally:
        link.close()
        vehicle.stop()


def test_mavsdk_reads_telemetry_and_sends_position_yaw_setpoints(
        vehicle_and_link: tuple[FakeVehicle, MavsdkLink]) -> None:
    vehicle, link = vehicle_and_link
    info = link.connect(3.0)
    assert info.autopilot is AutopilotKind.PX4 and info.driver == "mavsdk"
    link.wait_ready(3.0)
    sample = link.telemetry()
    assert sample is not None
    assert sample.telemetry.position_ned_m == pytest.approx((1.0, 2.0, -0.5))
    assert sample.telemetry.yaw_rad == pytest.approx(0.25, abs=1e-3)
    link.send_setpoint(Setpoint(1.5, -0.5, -1.1, 0.3))
    deadline = time.monotonic() + 2.0
    while not vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED") and time.monotonic() < deadline:
        time.sleep(0.01)
    sp = vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")[0]
    assert sp.coordinate_frame == M.MAV_FRAME_LOCAL_NED and sp.type_mask == 0x09F8
    assert (sp.x, sp.y, sp.z) == pytest.approx((1.5, -0.5, -1.1))
    assert sp.yaw == pytest.approx(0.3, abs=1e-4)
