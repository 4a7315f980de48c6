"""IPS (paper Algorithm 2) on synthetic cv2 frames: VTP, sector, marker, bad input, overlay."""

from __future__ import annotations

import math
from fractions import Fraction

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from companion.core.ips import FrameError, ImageProcessor, IpsResult
from companion.core.params import IpsParams, preset
from companion.view.overlay import VTP_RGB, draw_overlay

W, H = 160, 120
GREY = (128, 128, 128)
RED = (255, 0, 0)
PRESETS = {name: preset(name).ips for name in ("paper", "authors")}
Frame = NDArray[np.uint8]
# (eroded mask, VTP (row, col), marker (row, col, pixels))
Reference = tuple[Frame, tuple[float, float] | None, tuple[float, float, int] | None]


def blank(w: int = W, h: int = H) -> Frame:
    return np.full((h, w, 3), GREY, np.uint8)


def direction(bearing_deg: float) -> tuple[float, float]:
    """(d_row, d_col) of a bearing: 0 = image up (body forward), 90 = image right."""
    b = math.radians(bearing_deg)
    return -math.cos(b), math.sin(b)


def draw_arm(frame: Frame, bearing_deg: float, width_px: float = 17.0) -> Frame:
    """A red line from the image centre outwards (the 10 cm line is ~15..19 px wide)."""
    h, w = frame.shape[:2]
    dr, dc = direction(bearing_deg)
    far = 2 * (h + w)
    centre = (round(w / 2), round(h / 2))
    cv2.line(
        frame, centre, (round(w / 2 + far * dc), round(h / 2 + far * dr)), RED, round(width_px)
    )
    return frame


def exact_band(w: int, h: int, angle_deg: float, width_px: float, length_px: float = 1e9) -> Frame:
    """A red band through the centre: pixels within width/2 of its axis (and length/2 of
    the centre along it)."""
    rr, cc = np.mgrid[0:h, 0:w].astype(np.float64)
    a = math.radians(angle_deg)
    across = np.abs((rr - h / 2) * math.cos(a) - (cc - w / 2) * math.sin(a))
    along = np.abs((rr - h / 2) * math.sin(a) + (cc - w / 2) * math.cos(a))
    frame = blank(w, h)
    frame[(across <= width_px / 2) & (along <= length_px / 2)] = RED
    return frame


def exact_disc(frame: Frame, centre_rc: tuple[float, float], diameter_px: float) -> Frame:
    h, w = frame.shape[:2]
    rr, cc = np.mgrid[0:h, 0:w].astype(np.float64)
    frame[(rr - centre_rc[0]) ** 2 + (cc - centre_rc[1]) ** 2 <= (diameter_px / 2) ** 2] = RED
    return frame


def angle_diff_deg(a_rad: float, b_deg: float) -> float:
    return abs((math.degrees(a_rad) - b_deg + 180.0) % 360.0 - 180.0)


def reference(params: IpsParams, frame: Frame, prev_rad: float | None) -> Reference:
    """Algorithm 2 done the plain way (full kernels, brute force): (mask, VTP, marker)."""
    h, w = frame.shape[:2]
    s = w / params.reference_width_px
    # F >= K_T exactly: a R - b G - c B >= a K_T with a the common denominator of 1/G_G, 1/G_B
    inv_g, inv_b = 1 / Fraction(params.green_divisor), 1 / Fraction(params.blue_divisor)
    a = math.lcm(inv_g.denominator, inv_b.denominator)
    rgb = frame.astype(object)
    f = a * rgb[..., 0] - int(a * inv_g) * rgb[..., 1] - int(a * inv_b) * rgb[..., 2]
    binary = np.where(f >= a * params.threshold, 255, 0).astype(np.uint8)
    k = round(params.erosion_px * s)
    mask = binary.copy()
    if k > 1:
        mask = np.asarray(cv2.erode(binary, np.ones((k, k), np.uint8), anchor=((k - 1) // 2,) * 2))
    rows, cols = np.mgrid[0:h, 0:w]
    rc, cc = (h - 1) / 2, (w - 1) / 2  # the optical centre
    d2 = (rows - rc) ** 2 + (cols - cc) ** 2
    sel = (d2 >= (params.r_min_px * s) ** 2) & (d2 <= (params.r_max_px * s) ** 2) & (mask > 0)
    if prev_rad is not None:
        theta = np.arctan2(cols - cc, rc - rows)
        sel &= (
            np.abs((theta - prev_rad + math.pi) % (2 * math.pi) - math.pi) <= params.sector_rad / 2
        )
    vtp = (float(rows[sel].mean()), float(cols[sel].mean())) if sel.any() else None
    r2 = math.floor((params.marker_erosion_radius_px * s) ** 2 + 1e-9)
    ri = math.isqrt(r2)
    dy, dx = np.mgrid[-ri : ri + 1, -ri : ri + 1]
    left = cv2.erode(binary, (dy * dy + dx * dx <= r2).astype(np.uint8)) > 0
    if not left.any():
        return mask.astype(np.uint8), vtp, None
    return (
        mask.astype(np.uint8),
        vtp,
        (float(rows[left].mean()), float(cols[left].mean()), int(left.sum())),
    )


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("bearing", range(0, 360, 30))
def test_line_from_centre_gives_its_bearing(name: str, bearing: int) -> None:
    ips = ImageProcessor(PRESETS[name], W, H)
    res = ips.process(draw_arm(blank(), bearing), detect_marker=True)
    assert res.flag_vtp and res.bearing_rad is not None
    assert angle_diff_deg(res.bearing_rad, bearing) <= 3.0
    e_x, e_y = res.error_px
    assert math.hypot(e_x, e_y) == pytest.approx(27.0, abs=1.5)  # the VTP lies on the annulus
    assert not res.flag_marker  # the 10 cm line is not the marker
    assert ips.bearing_rad == res.bearing_rad  # the next sector is centred on it


def test_error_convention_up_is_forward_right_is_right() -> None:
    ips = ImageProcessor(PRESETS["paper"], W, H)
    up = ips.process(draw_arm(blank(), 0))
    assert up.error_px[0] > 25 and abs(up.error_px[1]) < 1  # e_x > 0: ahead
    ips.reset()
    right = ips.process(draw_arm(blank(), 90))
    assert right.error_px[1] > 25 and abs(right.error_px[0]) < 1  # e_y > 0: to the right
    assert right.vtp_rc is not None and right.vtp_rc[1] > W / 2


@pytest.mark.parametrize("name", PRESETS)
def test_corner_sector_follows_previous_bearing(name: str) -> None:
    ips = ImageProcessor(PRESETS[name], W, H)
    first = ips.process(draw_arm(blank(), 0))
    assert first.sector == (None, 2 * math.pi)  # first frame: the whole annulus
    corner = draw_arm(draw_arm(blank(), 180), 45)  # at the corner: behind and ahead-right
    res = ips.process(corner)
    assert res.sector[0] == first.bearing_rad and res.sector[1] == PRESETS[name].sector_rad
    assert res.bearing_rad is not None and angle_diff_deg(res.bearing_rad, 45) <= 3.0
    fresh = ImageProcessor(PRESETS[name], W, H).process(corner)  # no sector: both arms count
    assert fresh.bearing_rad is not None and angle_diff_deg(fresh.bearing_rad, 45) > 20


def test_no_line_flags_off_and_keeps_the_sector() -> None:
    ips = ImageProcessor(PRESETS["paper"], W, H)
    seen = ips.process(draw_arm(blank(), 60))
    res = ips.process(blank())
    assert not res.flag_vtp and res.vtp_rc is None and res.bearing_rad is None
    assert res.error_px == (0.0, 0.0) and res.path_pixels == 0
    assert not res.flag_marker and res.marker_error_px == (0.0, 0.0)
    assert ips.bearing_rad == seen.bearing_rad  # the paper keeps the last bearing
    ips.reset()
    assert ips.process(draw_arm(blank(), 200)).sector[0] is None


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("centre_rc", [(60.0, 80.0), (37.0, 121.0), (90.0, 30.0)])
def test_marker_only_centroid_within_one_pixel(name: str, centre_rc: tuple[float, float]) -> None:
    frame = exact_disc(blank(), centre_rc, 33.0)
    res = ImageProcessor(PRESETS[name], W, H).process(frame, detect_marker=True)
    assert res.flag_marker and res.marker_rc is not None
    assert abs(res.marker_rc[0] - centre_rc[0]) <= 1 and abs(res.marker_rc[1] - centre_rc[1]) <= 1
    assert res.marker_error_px == pytest.approx((59.5 - res.marker_rc[0], res.marker_rc[1] - 79.5))


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("width_px", [15.0, 17.0, 19.0])
@pytest.mark.parametrize("angle", [0, 17, 45, 71, 90, 128])
def test_marker_erosion_removes_the_10cm_line(name: str, width_px: float, angle: int) -> None:
    # A 100 px stretch of line inside the frame. (Where a line leaves the frame, only the part
    # of the disc inside the image has to be red - MATLAB pads erosions with 1 - so a 19 px line
    # crossing the border at 45 degrees can leave a few marker pixels there, in the model too.)
    frame = exact_band(W, H, angle, width_px, length_px=100)
    res = ImageProcessor(PRESETS[name], W, H).process(frame)
    assert res.flag_vtp  # the line is followed ...
    assert not res.flag_marker and res.marker_pixels == 0  # ... and never taken for the marker


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("diameter_px", [29.0, 33.0, 38.0])
def test_marker_erosion_keeps_the_20cm_disc_at_the_line_end(name: str, diameter_px: float) -> None:
    frame = exact_band(W, H, 25, 17.0)
    frame[:, 100:] = GREY  # the line ends ...
    exact_disc(frame, (50.0, 100.0), diameter_px)  # ... in the end marker
    res = ImageProcessor(PRESETS[name], W, H).process(frame)
    assert res.flag_marker and res.marker_rc is not None
    # The line widens the disc where it joins, which pulls the centroid by up to ~1.6 px.
    assert abs(res.marker_rc[0] - 50.0) <= 2 and abs(res.marker_rc[1] - 100.0) <= 2
    assert not ImageProcessor(PRESETS[name], W, H).process(frame, detect_marker=False).flag_marker


def test_colour_test_is_exact_and_signed() -> None:
    ips = ImageProcessor(PRESETS["paper"], W, H)  # K_T = 150, G_G = G_B = 2
    for rgb, path in (
        ((150, 0, 0), True),
        ((150, 1, 0), False),
        ((255, 210, 0), True),
        ((255, 211, 0), False),
        ((0, 255, 255), False),
        ((255, 255, 255), False),
    ):
        ips.reset()
        frame = np.full((H, W, 3), rgb, np.uint8)
        assert ips.process(frame).flag_vtp is path, rgb  # no uint8 wrap-around


@pytest.mark.parametrize(("w", "h", "n"), [(160, 120, 12), (640, 480, 4), (101, 83, 6)])
def test_fast_paths_equal_the_plain_algorithm(w: int, h: int, n: int) -> None:
    rng = np.random.default_rng(7)
    s = w / 160
    for name, params in PRESETS.items():
        ips, prev = ImageProcessor(params, w, h), None
        for i in range(n):
            frame = blank(w, h)
            if i % 3:
                frame = np.clip(frame + rng.normal(0, 10, frame.shape), 0, 255).astype(np.uint8)
            for _ in range(1 + i % 2):
                c = (int(rng.integers(0, w)), int(rng.integers(0, h)))
                a = rng.uniform(0, 2 * math.pi)
                end = (int(c[0] + 300 * s * math.cos(a)), int(c[1] + 300 * s * math.sin(a)))
                cv2.line(frame, c, end, RED, int(rng.uniform(12, 24) * s))
            if i % 2 == 0:
                c = (int(rng.integers(0, w)), int(rng.integers(0, h)))
                cv2.circle(frame, c, int(rng.uniform(12, 20) * s), RED, -1)
            res = ips.process(frame)
            mask, vtp, marker = reference(params, frame, prev)
            assert np.array_equal(res.mask, mask), (name, i)
            assert (res.vtp_rc is None) == (vtp is None)
            if vtp is not None and res.vtp_rc is not None:
                assert res.vtp_rc == pytest.approx(vtp, abs=1e-9)
                prev = res.bearing_rad
            if marker is None:
                assert res.marker_rc is None and res.marker_pixels == 0
            else:
                assert res.marker_rc == pytest.approx(marker[:2], abs=1e-9)
                assert res.marker_pixels == marker[2]


@pytest.mark.parametrize(
    "params",
    [
        IpsParams(green_divisor=2.5, blue_divisor=3.0, threshold=90, erosion_px=5),  # transform
        IpsParams(green_divisor=1 / 64, threshold=200, erosion_px=3),  # float64 fallback
        IpsParams(erosion_px=0, sector_rad=2 * math.pi, threshold=120),  # no square erosion
    ],
)
def test_other_parameters_equal_the_plain_algorithm(params: IpsParams) -> None:
    rng = np.random.default_rng(11)
    ips, prev = ImageProcessor(params, W, H), None
    for _ in range(8):
        frame = rng.integers(0, 256, (H, W, 3), dtype=np.uint8) // 4 + 60
        cv2.line(
            frame, (int(rng.integers(0, W)), 0), (int(rng.integers(0, W)), H), (250, 30, 60), 18
        )
        cv2.circle(frame, (int(rng.integers(0, W)), int(rng.integers(0, H))), 17, (255, 0, 0), -1)
        res = ips.process(frame)
        mask, vtp, marker = reference(params, frame, prev)
        assert np.array_equal(res.mask, mask)
        assert res.vtp_rc == (pytest.approx(vtp, abs=1e-9) if vtp else None)
        assert res.marker_rc == (pytest.approx(marker[:2], abs=1e-9) if marker else None)
        prev = res.bearing_rad if res.flag_vtp else prev


def test_sizes_scale_with_the_frame_width() -> None:
    big = ImageProcessor(PRESETS["paper"], 640, 480)
    assert big.r_min_px == 104.0 and big.r_max_px == 112.0
    res = big.process(draw_arm(blank(640, 480), 120, width_px=68))
    assert res.bearing_rad is not None and angle_diff_deg(res.bearing_rad, 120) <= 3.0
    assert not res.flag_marker
    disc = big.process(exact_disc(blank(640, 480), (300.0, 200.0), 132.0))
    assert disc.marker_rc is not None and disc.marker_rc == pytest.approx((300.0, 200.0), abs=1)


@pytest.mark.parametrize(
    ("frame", "match"),
    [
        (np.zeros((H, W, 3), np.float32), "dtype"),
        (np.zeros((H, W), np.uint8), "shape"),
        (np.zeros((H, W, 4), np.uint8), "shape"),
        (np.zeros((H + 1, W, 3), np.uint8), "built for 160x120"),
        (np.zeros((W, H, 3), np.uint8), "built for 160x120"),
        ([[0, 0, 0]], "numpy array"),
    ],
)
def test_bad_frames_raise_frame_error(frame: object, match: str) -> None:
    ips = ImageProcessor(PRESETS["paper"], W, H)
    with pytest.raises(FrameError, match=match):
        ips.process(frame)  # type: ignore[arg-type]
    assert issubclass(FrameError, ValueError)


def test_non_contiguous_frames_are_fine() -> None:
    frame = draw_arm(blank(), 70)
    flipped = np.ascontiguousarray(frame[:, ::-1])[:, ::-1]  # a strided view of the same image
    assert not flipped.flags.c_contiguous
    a = ImageProcessor(PRESETS["paper"], W, H).process(frame)
    b = ImageProcessor(PRESETS["paper"], W, H).process(flipped)
    assert a.vtp_rc == b.vtp_rc and np.array_equal(a.mask, b.mask)


def test_odd_but_valid_input_does_not_crash() -> None:
    ips = ImageProcessor(PRESETS["authors"], W, H)
    for frame in (
        np.zeros((H, W, 3), np.uint8),
        np.full((H, W, 3), RED, np.uint8),
        np.random.default_rng(3).integers(0, 256, (H, W, 3), dtype=np.uint8),
    ):
        res = ips.process(frame)
        assert isinstance(res, IpsResult) and res.mask.shape == (H, W)
    red = ips.process(np.full((H, W, 3), RED, np.uint8))
    assert red.flag_vtp and red.flag_marker  # all red: everything survives
    assert red.marker_rc == pytest.approx((59.5, 79.5))


def test_overlay_draws_on_a_copy() -> None:
    frame = draw_arm(blank(), 30)
    res = ImageProcessor(PRESETS["paper"], W, H).process(frame)
    before = frame.copy()
    out = draw_overlay(frame, res)
    assert np.array_equal(frame, before) and out.shape == frame.shape and out.dtype == np.uint8
    assert res.vtp_rc is not None
    row, col = round(res.vtp_rc[0]), round(res.vtp_rc[1])
    assert tuple(out[row, col]) == VTP_RGB
    assert not np.array_equal(out, frame)
    with pytest.raises(FrameError):
        draw_overlay(blank(320, 240), res)
