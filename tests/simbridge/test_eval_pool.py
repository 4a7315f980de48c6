"""simbridge eval's process pool gives the rows a serial run gives, crashes included."""

from __future__ import annotations

import pytest

from simbridge.eval.missions import CRASHED, Mission, missions
from simbridge.eval.pool import fly_all
from simbridge.world.track import builtin_track, parse_track_csv
from tests.support.tracks import SHORT_TRACK_CSV


@pytest.mark.realtime  # starts worker processes
def test_serial_and_two_workers_give_identical_rows() -> None:
    tracks = [parse_track_csv(SHORT_TRACK_CSV, "short"), builtin_track()]
    todo = missions(["redline", "paper"], tracks, ["clean", "noise+blur"], 1)
    todo.insert(3, Mission("no-such-preset", tracks[0], "clean", 0))
    serial = fly_all(todo, workers=1)
    done: list[str] = []
    pooled = fly_all(todo, workers=2, progress=lambda row: done.append(row["track"]))
    assert pooled == serial
    assert len(done) == len(todo)
    assert serial[3]["failure_kind"] == CRASHED
    assert sum(r["success"] for r in serial) >= 6  # real flights, most of them on the marker
