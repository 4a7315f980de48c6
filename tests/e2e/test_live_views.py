"""The live views during real flights: ``simbridge serve`` + ``companion run --view`` watched
in a headless Chromium, and ``companion run --foxglove`` watched by a Foxglove WebSocket client.
"""

from __future__ import annotations

import base64
import itertools
import json
import time

import cv2
import numpy as np
import pytest

from companion.flightlog import schema as s
from redline_tools.view_screenshot import HeadlessPage, find_chromium
from tests.support.flights import Processes, assert_landed_on_marker
from tests.support.foxglove_client import subscribe_all
from tests.support.ports import free_port
from tests.support.processes import wait_for_line

_PAGE = """({state: document.getElementById('state').textContent,
             width: document.getElementById('frame').naturalWidth,
             updates: Number(document.getElementById('updates').textContent) || 0,
             link: document.getElementById('link').textContent})"""


@pytest.mark.realtime
@pytest.mark.skipif(find_chromium() is None, reason="no Chromium (apt-get install chromium)")
def test_the_page_shows_frames_and_the_mission_state_as_it_changes(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    port = free_port()
    proc, out, err, summary = procs.start_companion("--connect", sim.connect, "--max-time", "60",
                                                    "--view", str(port))
    url = f"http://127.0.0.1:{port}/"
    wait_for_line(out, f"live: {url}", proc)
    seen: list[dict[str, object]] = []
    with HeadlessPage(url) as page:
        while proc.poll() is None:
            seen.append(page.evaluate(_PAGE))
            if seen[-1]["state"] == "FOLLOWING" and not (procs.tmp / "view.png").exists():
                page.screenshot(procs.tmp / "view.png")  # kept with the test's files
            time.sleep(0.2)
    run = procs.finish(proc, out, err, summary, 10)
    assert_landed_on_marker(run, sim)
    states = [str(v["state"]) for v in seen]
    changes = [a for a, b in itertools.pairwise(states) if a != b]
    assert {"TAKEOFF", "FOLLOWING"} <= set(states), states
    assert len(changes) >= 2, f"the state text changed {len(changes)} times: {states}"
    assert max(int(str(v["width"])) for v in seen) == 2 * 320 + 4  # camera | mask, 2x
    assert max(int(str(v["updates"])) for v in seen) >= 10  # the page counts them each second


@pytest.mark.realtime
def test_foxglove_receives_every_channel_of_the_flight_log(procs: Processes) -> None:
    pytest.importorskip("foxglove")
    sim = procs.start_sim(procs.track(), "px4")
    port = free_port()
    proc, out, err, summary = procs.start_companion("--connect", sim.connect, "--max-time", "60",
                                                    "--foxglove", str(port))
    wait_for_line(out, f"live: ws://127.0.0.1:{port}", proc)
    got = subscribe_all(f"ws://127.0.0.1:{port}", 60, stop_when=lambda: proc.poll() is not None)
    run = procs.finish(proc, out, err, summary, 10)
    assert_landed_on_marker(run, sim)
    advertised = {c["topic"]: c for c in got.channels.values()}
    assert set(advertised) == set(s.SCHEMAS)
    for topic, schema in s.SCHEMAS.items():  # the flight log's schemas, so its layouts work
        assert advertised[topic]["schemaName"] == schema["title"]
        assert json.loads(advertised[topic]["schema"]) == schema
        assert got.messages.get(topic), f"nothing received on {topic}"
    image = json.loads(got.messages[s.TOPIC_IMAGE][-1][1])
    png = cv2.imdecode(np.frombuffer(base64.b64decode(image["data"]), np.uint8), cv2.IMREAD_COLOR)
    assert png.shape == (120, 160, 3) and image["format"] == "png"
    steps = [json.loads(m) for _, m in got.messages[s.TOPIC_STEP]]
    assert {st["decision"]["state"] for st in steps} >= {"FOLLOWING", "END_MARKER"}
    ips = [json.loads(m) for _, m in got.messages[s.TOPIC_IPS]]
    assert any(r["flag_marker"] for r in ips)
    assert any("mission" in json.loads(m)["message"] for _, m in got.messages[s.TOPIC_LOG])
