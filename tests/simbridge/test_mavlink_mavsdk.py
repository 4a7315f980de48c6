"""The real MAVSDK library (4.x, ctypes binding) flies simbridge's PX4 persona: proof the persona
is real. simbridge runs in its own process on real UDP sockets, in real time."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.camera import Camera  # noqa: E402
from mavsdk.plugins.offboard import Offboard, OffboardError, PositionNedYaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry  # noqa: E402

from tests.support.ports import free_port  # noqa: E402
from tests.support.processes import Serve  # noqa: E402

pytestmark = pytest.mark.realtime


@pytest.fixture
def px4_port(serve: Serve) -> int:
    """A PX4-persona simbridge sending to a free port (its offboard-API link)."""
    port = free_port(socket.SOCK_DGRAM)
    serve.start("--mavlink", f"udpout:127.0.0.1:{port}", "--no-gcs", "--video-port", "0",
                "--controller", "px4", "--takeoff-alt", "0.6")
    return port


def _until(what: str, cond: Callable[[], bool], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.05)


def test_mavsdk_connects_arms_takes_off_flies_offboard_and_lands(px4_port: int) -> None:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    try:
        assert sdk.add_any_connection(f"udpin://0.0.0.0:{px4_port}") == ConnectionResult.SUCCESS
        system = sdk.first_autopilot(10.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel, action, offboard = Telemetry(system), Action(system), Offboard(system)
        camera = Camera(system)
        texts: list[str] = []
        lock = threading.Lock()

        def on_text(st: object, _ud: object) -> None:
            with lock:
                texts.append(getattr(st, "text", ""))

        tel.subscribe_status_text(on_text)
        _until("a healthy vehicle", lambda: tel.health_all_ok(), 5.0)
        _until("the camera component", lambda: system.has_camera(), 3.0)
        assert action.get_takeoff_altitude() == pytest.approx(0.6)  # MIS_TAKEOFF_ALT

        action.arm()
        action.takeoff()
        _until("take-off to 0.6 m", lambda: tel.position_velocity_ned().position.down_m < -0.55,
               8.0)
        _until("Hold after take-off", lambda: tel.flight_mode() == FlightMode.HOLD, 5.0)

        # MAVSDK's quick-start pattern, start() right after the first setpoint, is refused:
        # PX4 wants the setpoints streaming for a second first.
        offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -0.6, 0.0))
        with pytest.raises(OffboardError):
            offboard.start()
        _until("the refusal as STATUSTEXT", lambda: any("Offboard refused" in t for t in texts),
               2.0)
        time.sleep(1.2)  # MAVSDK has been streaming at 20 Hz meanwhile
        offboard.start()
        _until("OFFBOARD in the heartbeat", lambda: tel.flight_mode() == FlightMode.OFFBOARD, 3.0)

        offboard.set_position_ned(PositionNedYaw(0.8, 0.4, -0.6, 0.0))

        def arrived() -> bool:
            p = tel.position_velocity_ned().position
            return abs(p.north_m - 0.8) < 0.08 and abs(p.east_m - 0.4) < 0.08

        _until("the vehicle at (0.8, 0.4)", arrived, 8.0)

        action.land()
        _until("touch-down", lambda: tel.landed_state() == LandedState.ON_GROUND, 8.0)
        _until("auto-disarm after landing", lambda: not tel.armed(), 4.0)
        p = tel.position_velocity_ned().position
        assert (p.north_m, p.east_m) == pytest.approx((0.8, 0.4), abs=0.1)
        # MAVSDK's camera plugin found the camera component and its MJPEG stream meanwhile
        uri = camera.get_video_stream_info(100).settings.uri
        assert uri.startswith("http://127.0.0.1:") and uri.endswith("/stream.mjpg")
    finally:
        sdk.destroy()
