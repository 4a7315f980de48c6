"""A vehicle that reports NaN or infinite telemetry, through the real pymavlink and MAVSDK links
on a real UDP socket: its samples never become telemetry, so it is never ready to fly."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import pytest

from companion.adapters.mavsdk_link import MavsdkLink
from companion.adapters.pymavlink_link import PymavlinkLink
from companion.adapters.pymavlink_params import PymavlinkParams
from companion.adapters.vehicle_link import NotReady, VehicleLink
from tests.support.fake_vehicle import vehicle_and_link

FAST = PymavlinkParams(ack_timeout_s=0.05, heartbeat_timeout_s=0.5, mode_confirm_max_s=0.5)
LINKS: dict[str, Callable[[str], VehicleLink]] = {
    "pymavlink": lambda conn: PymavlinkLink(conn, FAST),
    "mavsdk": MavsdkLink,
}

pytestmark = pytest.mark.realtime


@pytest.mark.parametrize("driver", LINKS)
def test_a_nan_position_from_the_start_is_not_ready(driver: str) -> None:
    with vehicle_and_link(LINKS[driver]) as (vehicle, link):
        vehicle.position = (math.nan, 2.0, -0.5, 0.0, 0.0, 0.0)
        link.connect(5.0)
        with pytest.raises(NotReady, match=r"no position \(no LOCAL_POSITION_NED yet\)"):
            link.wait_ready(2.0)
        assert link.telemetry() is None


def test_telemetry_turning_infinite_goes_stale_on_the_last_finite_sample() -> None:
    with vehicle_and_link(LINKS["pymavlink"]) as (vehicle, link):
        link.connect(2.0)
        link.wait_ready(2.0)
        vehicle.position, vehicle.yaw = (math.inf, 2.0, -0.5, 0.0, 0.0, 0.0), math.nan
        time.sleep(0.3)  # a few of the fake's 20 Hz samples
        last = link.telemetry()
        time.sleep(0.3)
        sample = link.telemetry()
        assert sample is not None and last is not None
        assert sample.t_s == last.t_s  # nothing new arrived: the position is going stale
        assert sample.telemetry.position_ned_m == (1.0, 2.0, -0.5)
        assert sample.telemetry.yaw_rad == pytest.approx(0.25)


def test_garbage_and_bad_crc_from_the_vehicle_are_dropped_and_counted() -> None:
    with vehicle_and_link(LINKS["pymavlink"]) as (vehicle, link):
        link.connect(2.0)
        link.wait_ready(2.0)
        good = vehicle.mav.heartbeat_encode(2, 12, 0, 0, 3).pack(vehicle.mav)
        for bad in (b"\x00garbage\xfd\x09", good[:-1] + bytes([good[-1] ^ 0xFF])):
            vehicle.write(bad)
        deadline = time.monotonic() + 2.0
        while not link.dropped_input()["corrupt packets (garbage bytes, bad CRC)"] >= 2:
            assert time.monotonic() < deadline, link.dropped_input()
            time.sleep(0.02)
        link.ensure_alive()
        assert link.telemetry() is not None
