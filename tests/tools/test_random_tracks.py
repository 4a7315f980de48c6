"""redline-random-tracks: each preset's success rate over a seed range, failures listed."""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator

import pytest

from redline_tools.random_tracks import main


@pytest.fixture(autouse=True)
def _logging_back_on() -> Iterator[None]:
    yield
    logging.disable(logging.NOTSET)  # the tool silences INFO logs for the whole process


def test_prints_each_presets_rate_and_lists_the_failures(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["--seeds", "0-0", "--presets", "redline,paper"]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].startswith("redline  1/1 random tracks (seeds 0-0); mean mission time of "
                               "the successes ")
    assert lines[0].endswith(" s")
    assert lines[1] == "paper    0/1 random tracks (seeds 0-0); mean mission time of the " \
                       "successes -"
    assert lines[2].startswith("    seed 0: pilot gave up: ")  # the reason, from the pilot
    assert len(lines) == 3
    assert err.splitlines() == ["redline seed 0: ok", f"paper seed 0: {lines[2][12:]}"]


def test_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--seeds", "1-1", "--presets", "redline", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert list(report) == ["redline"]
    r = report["redline"]
    assert (r["tracks"], r["succeeded"], r["failures"]) == (1, 1, {})
    assert r["mean_mission_time_s"] > 0
