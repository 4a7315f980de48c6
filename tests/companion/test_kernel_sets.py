"""The OpenCV kernels (what ``companion run`` flies with, no numba) give the compiled kernels'
results to the bit: every colour, random masks, and whole recorded flights' decisions."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from companion.config.model import config_for
from companion.core import kernels as compiled
from companion.core import kernels_opencv as opencv
from companion.core.disc_erosion import DiscErosion, disc_rows
from companion.core.ips import ImageProcessor, colour_coefficients
from companion.core.kernel_set import opencv as opencv_set
from companion.core.params import PRESETS
from companion.core.pilot import Pilot
from companion.flightlog import FrameCall, read_flight_log
from tests.companion.test_kernels import blobs, every_colour

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.mark.parametrize("k", [0, 30, 100, 150, 255])
def test_the_colour_tests_agree_on_every_colour(k: int) -> None:
    red, green, blue = every_colour()
    a, b = np.empty_like(red), np.empty_like(red)
    for name in ("binarize_half_sum", "binarize_red_dominant"):
        getattr(compiled, name)(red, green, blue, k, a)
        getattr(opencv, name)(red, green, blue, k, b)
        assert np.array_equal(a, b), name
    params = PRESETS["authors"].ips
    coef = colour_coefficients(params)
    assert coef is not None
    compiled.binarize(red, green, blue, *coef[:3], k * coef[0], a)
    opencv.binarize(red, green, blue, *coef[:3], k * coef[0], b)
    assert np.array_equal(a, b) and 0 < np.count_nonzero(a) < a.size


@pytest.mark.parametrize("seed", range(6))
def test_the_erosions_agree_on_random_masks(seed: int) -> None:
    rng = np.random.default_rng(seed)
    img = blobs(rng, 120, 160)
    h, w = img.shape
    for k in (2, 5, 8):
        out = [np.empty_like(img), np.empty_like(img)]
        rows = np.empty((2, h * (w + k - 1)), np.uint8)
        cols = np.empty((2, (h + k - 1) * w), np.uint8)
        for i, kern in enumerate((compiled, opencv)):
            kern.erode_square(img, k, (k - 1) // 2, rows, cols, out[i])
        assert np.array_equal(*out), k
    for radius2 in (9, 80, 196):
        discs = [DiscErosion(disc_rows(radius2), h, w, kern) for kern in (compiled, opencv)]
        (a, sums_a), (b, sums_b) = (d.erode(img) for d in discs)
        assert sums_a == sums_b and np.array_equal(a, b), radius2


@pytest.mark.parametrize("seed", range(3))
def test_the_disc_erosion_agrees_at_640x480_with_a_large_disc(seed: int) -> None:
    rng = np.random.default_rng(seed)
    img = cv2.resize(blobs(rng, 120, 160), (640, 480), interpolation=cv2.INTER_NEAREST)
    discs = [DiscErosion(disc_rows(radius2), 480, 640, kern)
             for radius2 in (30 * 30, 56 * 56) for kern in (compiled, opencv)]
    results = [d.erode(img) for d in discs]
    for (a, sums_a), (b, sums_b) in zip(results[::2], results[1::2], strict=True):
        assert sums_a == sums_b and np.array_equal(a, b)
    assert results[0][1][0] > 0  # some pixels survive: the test decides something


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_every_presets_ips_results_agree_over_a_recorded_flight(preset: str) -> None:
    flight = read_flight_log(DATA / "corner.mcap")
    params = config_for(preset).pilot.ips
    ips = [ImageProcessor(params, flight.width_px, flight.height_px, kern)
           for kern in (compiled, opencv)]
    frames = [c for c in flight.calls if isinstance(c, FrameCall)]
    for call in frames[::3]:
        rgb = call.rgb()
        a, b = (p.process(rgb) for p in ips)
        assert np.array_equal(a.mask, b.mask)
        assert (a.vtp_rc, a.marker_rc, a.path_pixels, a.marker_pixels) == (
            b.vtp_rc, b.marker_rc, b.path_pixels, b.marker_pixels)


@pytest.mark.parametrize("log", ["straight", "corner", "degraded", "no_marker"])
def test_the_recorded_flights_decide_the_same_with_the_opencv_kernels(log: str) -> None:
    flight = read_flight_log(DATA / f"{log}.mcap")
    pilot = Pilot(flight.params, flight.width_px, flight.height_px, opencv_set())
    steps = 0
    for call in flight.calls:
        if isinstance(call, FrameCall):
            try:
                pilot.on_frame(call.t_s, call.rgb())
            except ValueError:
                assert flight.ips[call.call].get("error")
        else:
            assert pilot.step(call.t_s, call.telemetry) == call.decision, call.t_s
            steps += 1
    assert steps > 100


@pytest.mark.parametrize("seed", range(4))
def test_the_tracker_and_trajectory_loops_agree_on_random_inputs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    mask = blobs(rng, 120, 160)
    ring = rng.integers(-400, 400, 60)
    bearing = rng.uniform(-4.0, 4.0, 60)
    dr, dc = rng.integers(-3, 4, 60), rng.integers(-3, 4, 60)
    for heading in rng.uniform(-7.0, 7.0, 20):
        args = (mask, 60 * 160 + 80, ring, bearing, dr, dc, float(heading), 0.6)
        assert compiled.ring_sums(*args) == opencv.ring_sums(*args)
    pts = rng.normal(0.0, 1.0, (9, 2))
    seg = np.diff(pts, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    segments = np.column_stack([pts[:-1], seg, np.maximum(length**2, 1e-12), length,
                                np.concatenate([[0.0], np.cumsum(length)[:-1]])])
    flown = rng.normal(0.0, 1.0, (50, 2))
    north, east = rng.normal(0.0, 1.0, 40), rng.normal(0.0, 1.0, 40)
    north[3] = np.nan  # a NaN distance is not far
    for n, e in rng.normal(0.0, 1.5, (20, 2)):
        assert compiled.nearest_on_polyline(segments, n, e) == opencv.nearest_on_polyline(
            segments, n, e)
        assert np.array_equal(compiled.rows_within(flown, n, e, 0.5),
                              opencv.rows_within(flown, n, e, 0.5))
    far = compiled.far_from_all(north, east, flown, 0.05)
    assert np.array_equal(far, opencv.far_from_all(north, east, flown, 0.05))
    assert 0 < np.count_nonzero(far) < far.size and not far[3]
