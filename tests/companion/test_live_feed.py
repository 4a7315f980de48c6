"""The live views' feed and page updates, driven by a recorded flight (tests/data/straight.mcap)
replayed through a real core: what the flight loop publishes and what a page is sent."""

from __future__ import annotations

import base64
from pathlib import Path

import cv2
import numpy as np
import pytest

from companion.core.pilot import Pilot
from companion.flightlog import FrameCall, read_flight_log
from companion.view.live import FrameRecord, LiveFeed, LiveParams, LivePilot, StepRecord
from companion.view.overlay import camera_and_mask
from companion.view.server import FrameEncoder, ViewParams, parse_address, view_update

DATA = Path(__file__).resolve().parents[1] / "data"


def _fly(feed: LiveFeed, until_call: int | None = None) -> LivePilot:
    """The recorded straight flight's calls through a LivePilot around a fresh core."""
    flight = read_flight_log(DATA / "straight.mcap")
    pilot = LivePilot(Pilot(flight.params, flight.width_px, flight.height_px), feed,
                      lambda t: round(1e9 * (1000.0 + t)))
    for call in flight.calls:
        if until_call is not None and call.call >= until_call:
            break
        if isinstance(call, FrameCall):
            pilot.on_frame(call.t_s, call.rgb())
        else:
            pilot.step(call.t_s, call.telemetry)
    return pilot


def test_every_call_is_published_in_order_and_the_decisions_are_the_cores() -> None:
    feed = LiveFeed(LiveParams(record_max=100_000))
    queue = feed.subscribe()
    flight = read_flight_log(DATA / "straight.mcap")
    _fly(feed)
    records = list(queue)
    assert [r.call for r in records] == list(range(len(records)))
    assert len(records) == len(flight.calls)
    steps = [c for c in flight.calls if not isinstance(c, FrameCall)]
    published = [r for r in records if isinstance(r, StepRecord)]
    assert [r.decision for r in published] == [c.decision for c in steps]  # replays bit for bit
    assert published[0].time_ns == round(1e9 * (1000.0 + published[0].t_s))
    assert feed.frames == sum(isinstance(r, FrameRecord) for r in records)
    assert feed.step is published[-1]


def test_the_status_says_the_state_reason_rates_and_where_the_vehicle_is() -> None:
    feed = LiveFeed()
    _fly(feed)
    status = feed.status()
    flight = read_flight_log(DATA / "straight.mcap")
    last = [c for c in flight.calls if not isinstance(c, FrameCall)][-1]
    assert status["state"] == last.decision.state.name
    assert status["position_ned_m"] == list(last.telemetry.position_ned_m)
    frames = [c.t_s for c in flight.calls if isinstance(c, FrameCall)][-30:]
    assert status["frame_rate_hz"] == pytest.approx(29 / (frames[-1] - frames[0]))
    # lockstep: the frame and the step that acts on it share a time
    assert 0 <= status["latency_ms"] < 1e3 / status["frame_rate_hz"]


def test_a_reader_that_lags_loses_the_oldest_calls_and_the_flight_never_waits() -> None:
    feed = LiveFeed(LiveParams(record_max=100))
    queue = feed.subscribe()
    _fly(feed, until_call=500)
    assert [r.call for r in queue] == list(range(400, 500))


def test_the_path_is_sampled_every_period_and_bounded() -> None:
    feed = LiveFeed(LiveParams(path_period_s=0.1, path_max=40))
    _fly(feed)
    times = [p.t_s for p in feed.path]
    assert len(times) == 40
    assert min(np.diff(times)) >= 0.1 - 1e-9
    period_s = read_flight_log(DATA / "straight.mcap").params.planner.period_s
    assert max(np.diff(times)) < 0.1 + period_s + 1e-6  # the first step after each 0.1 s


def test_a_rejected_frame_is_shown_with_its_error_and_still_raises() -> None:
    feed = LiveFeed()
    pilot = _fly(feed, until_call=20)
    with pytest.raises(ValueError, match=r"10x10"):
        pilot.on_frame(1.0, np.zeros((10, 10, 3), np.uint8))
    assert feed.frame is not None and feed.frame.result is None
    encoder = FrameEncoder(feed, ViewParams())
    message = view_update(feed, encoder, 0, -1)[0]
    assert message["frame_error"] == feed.frame.error


def test_a_page_gets_the_newest_frame_once_with_overlay_and_mask_and_only_new_path() -> None:
    feed = LiveFeed()
    _fly(feed, until_call=200)
    encoder = FrameEncoder(feed, ViewParams(scale=3, jpeg_quality=95))
    first, path_next, call = view_update(feed, encoder, 0, -1)
    assert call == feed.frame_call() >= 0
    jpeg = base64.b64decode(first["frame"].split(",", 1)[1])
    shown = cv2.cvtColor(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR),
                         cv2.COLOR_BGR2RGB)
    record = feed.frame
    assert record is not None and record.result is not None
    expected = camera_and_mask(record.rgb, record.result, 3)
    assert shown.shape == expected.shape == (360, 2 * 480 + 4, 3)
    assert np.abs(shown.astype(int) - expected).mean() < 3  # JPEG's loss only
    assert len(first["path"]) == path_next == len(feed.path)
    again, path_again, _ = view_update(feed, encoder, path_next, call)
    assert "frame" not in again and again["path"] == [] and path_again == path_next


@pytest.mark.parametrize(("text", "address"), [
    ("8080", ("127.0.0.1", 8080)),
    ("0.0.0.0:9000", ("0.0.0.0", 9000)),
    ("[::1]:8080", ("::1", 8080)),
    ("localhost:0", ("localhost", 0)),
])
def test_view_addresses(text: str, address: tuple[str, int]) -> None:
    assert parse_address(text) == address


@pytest.mark.parametrize("text", ["", "host:", "8080x", "1.2.3.4:70000"])
def test_bad_view_addresses_say_what_is_expected(text: str) -> None:
    with pytest.raises(ValueError, match=r"\[HOST:\]PORT"):
        parse_address(text)
