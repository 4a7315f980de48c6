"""Redline's tracker: the flown path is never the way on, the marker is one blob, and a pixel
meets the floor where pinhole geometry (written out here) says, whatever the attitude."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from companion.core.ips import ImageProcessor
from companion.core.params import preset
from companion.core.tracking import PathTracker
from companion.core.types import Telemetry

W, H = 160, 120
RED = (255, 0, 0)
AT_HOVER = Telemetry((0.0, 0.0, -1.1), (0.0, 0.0, 0.0), 0.0, False)


def processor_and_tracker() -> tuple[ImageProcessor, PathTracker]:
    p = preset("redline")
    ips = ImageProcessor(p.ips, W, H)
    return ips, PathTracker(p.tracking, p.camera, ips)


def frame_with(*lines: tuple[tuple[int, int], tuple[int, int]], disc: tuple[int, int] | None = None,
               ) -> np.ndarray:
    f = np.full((H, W, 3), 128, np.uint8)
    for a, b in lines:
        cv2.line(f, a, b, RED, 15)
    if disc:
        cv2.circle(f, disc, 15, RED, -1)
    return f


def test_the_strip_flown_along_is_not_a_candidate() -> None:
    """A line through the image: behind (flown) and ahead. Only ahead may be the VTP."""
    ips, tracker = processor_and_tracker()
    for north in np.arange(-0.5, 0.0, 0.01):  # flown up from the south along the line
        tracker.remember(Telemetry((float(north), 0.0, -1.1), (0.0, 0.0, 0.0), 0.0, False))
    frame = frame_with(((80, 0), (80, 119)))
    r = tracker.refine(ips.process(frame, detect_marker=False), AT_HOVER, searching=False)
    assert r.flag_vtp and r.bearing_rad is not None
    assert abs(r.bearing_rad) < math.radians(5)  # straight ahead, not the centroid of both


def test_a_hairpin_is_taken_where_the_paper_sector_cannot_reach() -> None:
    """Coming north, the line turns back south-east by 150 degrees just ahead."""
    ips, tracker = processor_and_tracker()
    for north in np.arange(-0.5, 0.0, 0.01):
        tracker.remember(Telemetry((float(north), 0.0, -1.1), (0.0, 0.0, 0.0), 0.0, False))
    tracker.refine(ips.process(frame_with(((80, 119), (80, 45))), detect_marker=False),
                   AT_HOVER, searching=False)  # first: the line ahead, bearing 0
    apex = (80, 45)
    turn = math.radians(150)
    out = (round(80 + 120 * math.sin(turn)), round(45 - 120 * math.cos(turn)))
    frame = frame_with(((80, 119), apex), (apex, out))
    r = tracker.refine(ips.process(frame, detect_marker=False), AT_HOVER, searching=False)
    assert r.flag_vtp and r.bearing_rad is not None
    assert math.radians(60) < r.bearing_rad < math.radians(170)  # onto the outgoing strip


def test_marker_is_the_largest_blob_and_the_image_edge_is_floor() -> None:
    ips, tracker = processor_and_tracker()
    frame = frame_with(((0, 3), (159, 3)), disc=(110, 70))  # a line along the top edge
    r = tracker.refine(ips.process(frame, detect_marker=False), AT_HOVER, searching=True)
    assert r.flag_marker and r.marker_rc is not None
    assert math.dist(r.marker_rc, (70, 110)) < 1.0


def test_a_lone_line_is_no_marker() -> None:
    ips, tracker = processor_and_tracker()
    frame = frame_with(((0, 0), (159, 119)))
    r = tracker.refine(ips.process(frame, detect_marker=False), AT_HOVER, searching=True)
    assert not r.flag_marker


def _floor_ne_of(telemetry: Telemetry, fwd_px: float, right_px: float) -> tuple[float, float]:
    _, tracker = processor_and_tracker()
    north, east = tracker.floor_ne(telemetry, np.array([fwd_px]), np.array([right_px]))
    return float(north[0]), float(east[0])


BELOW_M = 0.1  # the camera hangs 0.1 m below the centre of mass, along the body's down axis
F_PX = (H / 2) / math.tan(math.radians(45.0) / 2)  # pinhole: 45 deg over the 120 px side


@pytest.mark.parametrize("pitch_deg", [-12.0, -5.0, 5.0, 12.0])
@pytest.mark.parametrize("fwd_px", [-30.0, 0.0, 25.0])
def test_a_pitched_vehicle_sees_the_floor_where_pinhole_geometry_puts_it(
        pitch_deg: float, fwd_px: float) -> None:
    """Nose up by theta tips the belly (and the lens) forward: body down is (sin, 0, cos) in
    NED. A pixel fwd_px above the centre looks atan(fwd_px / f) further forward."""
    theta = math.radians(pitch_deg)
    tel = Telemetry((0.0, 0.0, -1.1), (0.0, 0.0, 0.0), 0.0, False, 0.0, theta)
    camera_n, camera_h = BELOW_M * math.sin(theta), 1.1 - BELOW_M * math.cos(theta)
    expected_n = camera_n + camera_h * math.tan(theta + math.atan(fwd_px / F_PX))
    assert _floor_ne_of(tel, fwd_px, 0.0) == pytest.approx((expected_n, 0.0), abs=1e-9)


@pytest.mark.parametrize("roll_deg", [-10.0, 6.0])
@pytest.mark.parametrize("right_px", [-20.0, 0.0, 35.0])
def test_a_rolled_vehicle_sees_the_floor_where_pinhole_geometry_puts_it(
        roll_deg: float, right_px: float) -> None:
    """Right wing down by phi tips the lens left: body down is (0, -sin, cos) in NED."""
    phi = math.radians(roll_deg)
    tel = Telemetry((0.0, 0.0, -1.1), (0.0, 0.0, 0.0), 0.0, False, phi, 0.0)
    camera_e, camera_h = -BELOW_M * math.sin(phi), 1.1 - BELOW_M * math.cos(phi)
    expected_e = camera_e + camera_h * math.tan(math.atan(right_px / F_PX) - phi)
    assert _floor_ne_of(tel, 0.0, right_px) == pytest.approx((0.0, expected_e), abs=1e-9)


def test_yaw_turns_the_tilted_view_about_the_vertical() -> None:
    """Facing east (yaw 90 deg) and pitched nose up, the lens looks east: what pitch alone puts
    north of the vehicle is east of it."""
    theta = math.radians(8.0)
    tel = Telemetry((2.0, -1.0, -1.1), (0.0, 0.0, 0.0), math.pi / 2, False, 0.0, theta)
    ahead = BELOW_M * math.sin(theta) + (1.1 - BELOW_M * math.cos(theta)) * math.tan(theta)
    assert _floor_ne_of(tel, 0.0, 0.0) == pytest.approx((2.0, -1.0 + ahead), abs=1e-9)
