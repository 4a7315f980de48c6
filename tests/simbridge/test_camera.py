"""The simulated downward camera: where things land in the image, how big, and when it is safe.

Expected positions are computed here from the documented convention (pinhole, principal point
((W-1)/2, (H-1)/2), optical axis body +z, image up = body +x, image right = body +y), not with
the camera's own projection code.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from simbridge.sensors.camera import Camera, CameraParams, RenderError
from simbridge.world.floor import FloorError, FloorMap, FloorParams
from simbridge.world.track import Marker, Strip, Track, builtin_track
from tests.support.geometry import rotation

FAR_MARKER = Marker((6.0, 6.0))  # every Track needs a marker; this one is out of view
LEVEL = np.eye(3)
HOVER_NED = (0.0, 0.0, -1.1)  # the authors' 1.1 m hover: the camera is 1.0 m above the floor


def camera_for(
    strips: tuple[Strip, ...],
    marker: Marker = FAR_MARKER,
    floor: FloorParams | None = None,
    **params: Any,
) -> Camera:
    return Camera(CameraParams(**params), FloorMap(Track("test", strips, marker), floor))


@pytest.fixture(scope="module")
def builtin_floor() -> FloorMap:
    return FloorMap(builtin_track())


def coverage(frame: NDArray[np.uint8]) -> NDArray[np.float64]:
    """Fraction of red line in each pixel: on the grey 128 floor, R - G/2 - B/2 = 255 * coverage."""
    f = frame.astype(np.float64)
    return np.clip((f[..., 0] - f[..., 1] / 2 - f[..., 2] / 2) / 255.0, 0.0, 1.0)


def centroid(weights: NDArray[np.float64]) -> tuple[float, float]:
    """(col, row) centroid of a weight image."""
    rows, cols = np.indices(weights.shape)
    total = weights.sum()
    assert total > 0, "nothing red in the frame"
    return float((cols * weights).sum() / total), float((rows * weights).sum() / total)


def documented_intrinsics(params: CameraParams) -> tuple[float, float, float]:
    """(f, cx, cy) from the documentation: fov edge to edge, principal point at the centre."""
    side = params.height_px if params.fov_axis == "vertical" else params.width_px
    f = side / 2 / math.tan(params.fov_rad / 2)
    return f, (params.width_px - 1) / 2, (params.height_px - 1) / 2


def expected_pixel(
    params: CameraParams,
    point_ne: tuple[float, float],
    position: tuple[float, float, float],
    r: NDArray[Any],
) -> tuple[float, float]:
    """Project a floor point with the documented convention (independent of the Camera)."""
    f, cx, cy = documented_intrinsics(params)
    centre = np.asarray(position) + r @ np.asarray(params.offset_body_m)
    d = np.array([point_ne[0], point_ne[1], 0.0]) - centre
    right, back, down = d @ r[:, 1], -(d @ r[:, 0]), d @ r[:, 2]
    return cx + f * right / down, cy + f * back / down


def test_intrinsics_are_the_documented_ones() -> None:
    floor = FloorMap(Track("t", (Strip((0.0, 0.0), (0.5, 0.0)),), FAR_MARKER))
    vga = CameraParams(width_px=640, height_px=480, fov_axis="horizontal")
    for params in (CameraParams(), vga):
        k = Camera(params, floor).intrinsics
        f, cx, cy = documented_intrinsics(params)
        assert (k.fx, k.fy) == pytest.approx((f, f))
        assert (k.cx, k.cy) == (cx, cy)
    assert (CameraParams().intrinsics().cx, CameraParams().intrinsics().cy) == (79.5, 59.5)


# --- directions -------------------------------------------------------------------------------


def test_line_ahead_of_a_level_vehicle_is_in_the_upper_half_centre_columns() -> None:
    cam = camera_for((Strip((0.1, 0.0), (2.0, 0.0)),))
    f, cx, cy = documented_intrinsics(cam.params)
    cover = coverage(cam.render(HOVER_NED, LEVEL))
    rows, cols = np.nonzero(cover > 0.5)
    assert rows.size > 0
    assert rows.max() < cy
    assert abs(cols.mean() - cx) < 0.5
    # The strip starts 0.1 m ahead, 1.0 m below the camera: 0.1 * f pixels above the centre.
    # It runs off the top of the image, so the column's coverage sum is the edge row + 0.5.
    near_edge_row = cy - 0.1 * f / 1.0
    assert cover[:, 80].sum() - 0.5 == pytest.approx(near_edge_row, abs=0.25)


def test_line_east_of_the_vehicle_is_right_of_centre() -> None:
    cam = camera_for((Strip((0.0, 0.1), (0.0, 0.4)),))
    rows, cols = np.nonzero(coverage(cam.render(HOVER_NED, LEVEL)) > 0.5)
    assert cols.min() > cam.intrinsics.cx
    assert abs(rows.mean() - cam.intrinsics.cy) < 0.5


def test_facing_east_a_line_to_the_north_is_on_the_left() -> None:
    cam = camera_for((Strip((0.1, 0.0), (0.4, 0.0)),))
    rows, cols = np.nonzero(coverage(cam.render(HOVER_NED, rotation(yaw_rad=math.pi / 2))) > 0.5)
    assert cols.max() < cam.intrinsics.cx
    assert abs(rows.mean() - cam.intrinsics.cy) < 0.5


@pytest.mark.parametrize(
    ("roll_deg", "pitch_deg", "d_col_sign", "d_row_sign"),
    [(10.0, 0.0, 1, 0), (-10.0, 0.0, -1, 0), (0.0, 10.0, 0, 1), (0.0, -10.0, 0, -1)],
)
def test_tilting_the_vehicle_shifts_the_image_by_f_tan_angle(
    roll_deg: float, pitch_deg: float, d_col_sign: int, d_row_sign: int
) -> None:
    # Camera at the CoM so the shift is purely angular: a spot right below the vehicle moves
    # f * tan(angle) px. Rolling right tips the lens left, so the spot moves right; nose up
    # tips it forward, so the spot moves down the image.
    cam = camera_for((Strip((3.0, 3.0), (3.5, 3.0)),), Marker((0.0, 0.0)), offset_body_m=(0, 0, 0))
    level_col, level_row = centroid(coverage(cam.render(HOVER_NED, LEVEL)))
    r = rotation(math.radians(roll_deg), math.radians(pitch_deg))
    col, row = centroid(coverage(cam.render(HOVER_NED, r)))
    shift = cam.intrinsics.fx * math.tan(math.radians(10.0))
    assert col - level_col == pytest.approx(d_col_sign * shift, abs=0.5)
    assert row - level_row == pytest.approx(d_row_sign * shift, abs=0.5)


# --- scale and projection ---------------------------------------------------------------------


@pytest.mark.parametrize("fov_axis", ["vertical", "horizontal"])
@pytest.mark.parametrize(
    ("width_px", "height_px", "supersample"), [(160, 120, 1), (160, 120, 2), (640, 480, 1)]
)
def test_line_width_in_pixels_matches_metres_per_pixel(
    fov_axis: str, width_px: int, height_px: int, supersample: int
) -> None:
    cam = camera_for(
        (Strip((-1.0, 0.0), (1.0, 0.0)),),
        fov_axis=fov_axis,
        width_px=width_px,
        height_px=height_px,
        supersample=supersample,
    )
    cover = coverage(cam.render((0.0, 0.013, -1.1), LEVEL))  # off-centre: edges mid-pixel
    expected_px = 0.10 / cam.metres_per_pixel(1.0)
    for row in (0, height_px // 2, height_px - 1):
        assert cover[row].sum() == pytest.approx(expected_px, abs=1.0)
        assert np.count_nonzero(cover[row] >= 0.5) == pytest.approx(expected_px, abs=1.0)


def test_metres_per_pixel_at_one_metre_for_both_fov_axes() -> None:
    # 45 deg over 120 px (VRML97: the smaller side) or over 160 px.
    vertical = CameraParams().metres_per_pixel(1.0)
    horizontal = CameraParams(fov_axis="horizontal").metres_per_pixel(1.0)
    assert vertical == pytest.approx(2 * math.tan(math.radians(22.5)) / 120)  # 6.90 mm
    assert horizontal == pytest.approx(2 * math.tan(math.radians(22.5)) / 160)  # 5.18 mm
    assert CameraParams().metres_per_pixel(2.0) == pytest.approx(2 * vertical)
    with pytest.raises(RenderError, match="height_above_floor_m"):
        CameraParams().metres_per_pixel(0.0)


@pytest.mark.parametrize(
    ("width_px", "height_px", "supersample"), [(160, 120, 1), (160, 120, 2), (640, 480, 1)]
)
def test_marker_centroid_lands_where_the_projection_predicts(
    width_px: int, height_px: int, supersample: int
) -> None:
    marker = Marker((0.12, -0.08))
    cam = camera_for(
        (Strip((3.0, 3.0), (3.5, 3.0)),),
        marker,
        width_px=width_px,
        height_px=height_px,
        supersample=supersample,
    )
    position = (0.02, 0.01, -1.05)
    r = rotation(math.radians(4.0), math.radians(-3.0), math.radians(30.0))
    col, row = centroid(coverage(cam.render(position, r)))
    exp_col, exp_row = expected_pixel(cam.params, marker.centre, position, r)
    scale = width_px / 160  # 0.5 px of the 160 x 120 image
    assert abs(col - exp_col) <= 0.5 * scale
    assert abs(row - exp_row) <= 0.5 * scale
    assert cam.project((*marker.centre, 0.0), position, r) == pytest.approx((exp_col, exp_row))


def test_camera_sits_below_the_centre_of_mass() -> None:
    # Same CoM height, camera 0.1 m lower by default: the line looks 1.1 / 1.0 times wider.
    strips = (Strip((-1.0, 0.0), (1.0, 0.0)),)
    at_com = coverage(camera_for(strips, offset_body_m=(0, 0, 0)).render(HOVER_NED, LEVEL))
    below = coverage(camera_for(strips).render(HOVER_NED, LEVEL))
    assert below[60].sum() / at_com[60].sum() == pytest.approx(1.1 / 1.0, rel=0.03)


def test_builtin_track_start_is_under_the_vehicle(builtin_floor: FloorMap) -> None:
    cam = Camera(CameraParams(), builtin_floor)
    cover = coverage(cam.render(HOVER_NED, LEVEL))
    # The first strip heads south from the start: red below the centre, centred on the columns.
    col, row = centroid(cover)
    assert abs(col - cam.intrinsics.cx) < 0.5
    assert row > cam.intrinsics.cy
    assert cover[119, 80] == pytest.approx(1.0, abs=0.02)
    assert cover[40].max() == 0.0


# --- safety -----------------------------------------------------------------------------------


def test_upside_down_camera_sees_only_floor_colour() -> None:
    # Right above the line: a sky ray extended backwards would hit it, and must not be drawn.
    cam = camera_for((Strip((-1.0, 0.0), (1.0, 0.0), 0.5),))
    frame = cam.render(HOVER_NED, rotation(roll_rad=math.pi))
    assert (frame == 128).all()


def test_horizon_in_view_sky_is_floor_colour_and_ground_still_renders() -> None:
    # Pitched 75 deg nose up the camera looks north with the horizon across the top of the image.
    # A wide strip 7 m south sits where the sky rays would land if extended backwards; a strip
    # 5 m north is on the real ground in view.
    ghost = Strip((-7.5, -4.0), (-7.5, 4.0), 2.0)
    real = Strip((5.0, -4.0), (5.0, 4.0), 1.0)
    cam = camera_for((ghost, real), floor=FloorParams(resolution_m_per_px=0.01, margin_m=0.5))
    r = rotation(pitch_rad=math.radians(75.0))
    frame = cam.render((0.0, 0.0, -1.0), r)
    k = cam.intrinsics
    rows = np.arange(frame.shape[0])
    rays_down = (
        r
        @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        @ np.stack(
            [
                np.zeros_like(rows, dtype=float),
                (rows - k.cy) / k.fy,
                np.ones_like(rows, dtype=float),
            ]
        )
    )[2]
    sky = rays_down <= 0
    assert 0 < sky.sum() < frame.shape[0]
    assert (frame[sky] == 128).all()
    assert coverage(frame[~sky]).max() > 0.9


@pytest.mark.parametrize("position", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.5), (50.0, -50.0, -1.1)])
def test_camera_under_the_floor_or_off_the_raster_sees_floor_colour(
    position: tuple[float, float, float], builtin_floor: FloorMap
) -> None:
    cam = Camera(CameraParams(), builtin_floor)
    frame = cam.render(position, LEVEL)
    assert frame.shape == (120, 160, 3)
    assert (frame == 128).all()


@pytest.mark.parametrize(
    ("position", "r", "match"),
    [
        ((0.0, 0.0), LEVEL, "shapes"),
        (HOVER_NED, np.eye(4), "shapes"),
        ((0.0, math.nan, -1.0), LEVEL, "NaN"),
        (HOVER_NED, 2 * np.eye(3), "orthonormal"),
    ],
)
def test_bad_pose_raises(position: Any, r: Any, match: str, builtin_floor: FloorMap) -> None:
    cam = Camera(CameraParams(), builtin_floor)
    with pytest.raises(RenderError, match=match):
        cam.render(position, r)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width_px": 0}, "width_px"),
        ({"height_px": 12.5}, "height_px"),
        ({"fov_rad": 45.0}, "degrees"),
        ({"fov_rad": 0.0}, "fov_rad"),
        ({"fov_axis": "diagonal"}, "fov_axis"),
        ({"offset_body_m": (0.0, 0.1)}, "offset_body_m"),
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"rate_hz": -5.0}, "rate_hz"),
        ({"rate_hz": math.inf}, "rate_hz"),
        ({"latency_s": -0.01}, "latency_s"),
        ({"noise_std": -1.0}, "noise_std"),
        ({"blur_px": math.nan}, "blur_px"),
        ({"exposure": 0.0}, "exposure"),
        ({"supersample": 0}, "supersample"),
        ({"seed": 1.5}, "seed"),
    ],
)
def test_bad_camera_params_raise(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(RenderError, match=match):
        CameraParams(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"texture": "marble"}, "texture"),
        ({"floor_rgb": (128, 128, 300)}, "floor_rgb"),
        ({"line_rgb": (255, 0)}, "line_rgb"),
        ({"resolution_m_per_px": 0.0}, "resolution_m_per_px"),
        ({"margin_m": -1.0}, "margin_m"),
        ({"texture_contrast": 200}, "texture_contrast"),
    ],
)
def test_bad_floor_params_raise(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(FloorError, match=match):
        FloorParams(**kwargs)


def test_absurd_floor_resolution_is_refused_before_allocating() -> None:
    with pytest.raises(FloorError, match="resolution_m_per_px"):
        FloorMap(builtin_track(), FloorParams(resolution_m_per_px=1e-5))


def test_rate_and_latency_are_parameters_for_the_loop() -> None:
    params = CameraParams()
    assert (params.rate_hz, params.period_s, params.latency_s) == (5.0, 0.2, 0.0)


# --- effects and textures ---------------------------------------------------------------------


def test_seeded_noise_is_deterministic_and_off_by_default() -> None:
    strips = (Strip((-1.0, 0.0), (1.0, 0.0)),)
    floor = FloorMap(Track("test", strips, FAR_MARKER))
    poses = [((0.0, 0.01 * i, -1.1), LEVEL) for i in range(3)]
    a, b, c = (Camera(CameraParams(noise_std=6.0, seed=s), floor) for s in (7, 7, 8))
    frames_a = [a.render(*pose) for pose in poses]
    frames_b = [b.render(*pose) for pose in poses]
    assert all(np.array_equal(fa, fb) for fa, fb in zip(frames_a, frames_b, strict=True))
    assert not np.array_equal(frames_a[0], c.render(*poses[0]))
    a.reset()
    assert np.array_equal(frames_a[0], a.render(*poses[0]))
    grey = frames_a[0][:, :40].astype(float)  # floor only, far from the line
    assert grey.std() == pytest.approx(6.0, rel=0.1)
    clean = Camera(CameraParams(), floor).render(*poses[0])
    assert (clean[:, :40] == 128).all()


def test_exposure_scales_and_blur_spreads_without_moving_the_line() -> None:
    strips = (Strip((-1.0, 0.0), (1.0, 0.0)),)
    floor = FloorMap(Track("test", strips, FAR_MARKER))
    sharp = Camera(CameraParams(), floor).render(HOVER_NED, LEVEL)
    dim = Camera(CameraParams(exposure=0.5), floor).render(HOVER_NED, LEVEL)
    assert (dim[:, :40] == 64).all()
    blurred = Camera(CameraParams(blur_px=2.0), floor).render(HOVER_NED, LEVEL)
    s, b = coverage(sharp)[60], coverage(blurred)[60]
    assert np.count_nonzero(b > 0.02) > np.count_nonzero(s > 0.02) + 4
    assert b.sum() == pytest.approx(s.sum(), rel=0.02)
    assert centroid(b[None, :])[0] == pytest.approx(centroid(s[None, :])[0], abs=0.05)


@pytest.mark.parametrize("texture", ["checker", "noise"])
def test_textured_floor_keeps_the_line_pure_red_and_the_mean_grey(texture: str) -> None:
    track = builtin_track()
    a = FloorMap(track, FloorParams(texture=texture, seed=3))  # type: ignore[arg-type]
    b = FloorMap(track, FloorParams(texture=texture, seed=3))  # type: ignore[arg-type]
    assert np.array_equal(a.raster, b.raster)
    col, row = (a.ne_to_px() @ np.array([-0.5, 0.0, 1.0]))[:2]  # on the first strip
    assert tuple(a.raster[round(row), round(col)]) == (255, 0, 0)
    corner = a.raster[:200, :200].astype(float)
    assert abs(corner.mean() - 128) < 8 and corner.std() > 10
    assert corner[..., 0].tolist() == corner[..., 1].tolist()  # brightness only: still grey


def test_floor_and_line_colours_are_parameters() -> None:
    params = FloorParams(floor_rgb=(90, 100, 110), line_rgb=(250, 10, 20))
    floor = FloorMap(builtin_track(), params)
    frame = Camera(CameraParams(), floor).render(HOVER_NED, LEVEL)
    assert tuple(frame[0, 0]) == (90, 100, 110)
    assert tuple(frame[110, 80]) == (250, 10, 20)
    assert tuple(Camera(CameraParams(), floor).render((0, 0, 0.5), LEVEL)[5, 5]) == (90, 100, 110)


def test_every_mipmap_level_puts_the_marker_at_the_same_place() -> None:
    marker = Marker((0.3, -0.2))
    floor = FloorMap(Track("test", (Strip((2.0, 2.0), (2.5, 2.0)),), marker))
    for level, raster in enumerate(floor.levels):
        expected = (floor.ne_to_px(level) @ np.array([*marker.centre, 1.0]))[:2]
        cols, rows = np.indices(raster.shape[:2])[::-1]
        near = np.hypot(cols - expected[0], rows - expected[1]) * floor.resolution_m_per_px(level)
        col, row = centroid(coverage(raster) * (near < 0.15))
        assert abs(col - expected[0]) < 0.05 and abs(row - expected[1]) < 0.05, level
