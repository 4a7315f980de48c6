"""redline-fault-matrix: how a row is judged from the truth, the table, and the fast scenarios
flown for real (``simbridge serve`` and ``companion run`` processes)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from redline_tools.fault_matrix.flight import FlightSetup, fly
from redline_tools.fault_matrix.judge import judge
from redline_tools.fault_matrix.main import flights, format_table, main
from redline_tools.fault_matrix.scenarios import SCENARIOS, select
from simbridge.world.track import parse_track_csv
from tests.tools.conftest import SHORT_TRACK

TRACK = parse_track_csv(SHORT_TRACK, "short")  # the marker's centre is at N 1.15 m


def truth(path: list[tuple[float, float, float]], final_ne: tuple[float, float],
          landed: bool = True, mode: str = "LAND", dt_s: float = 1.0) -> dict[str, Any]:
    """A --truth-out document: a sample every ``dt_s`` along ``path`` (north, east, down);
    airborne between the first and the last sample."""
    samples = [[dt_s * i, n, e, d, True, i in (0, len(path) - 1) and (i == 0 or landed)]
               for i, (n, e, d) in enumerate(path)]
    return {"samples": samples, "modes": [],
            "final": {"position_ned_m": [*final_ne, 0.0], "armed": not landed, "mode": mode,
                      "landed_state": "ON_GROUND" if landed else "IN_AIR", "failsafe": None}}


ALONG_LINE = [(0.0, 0.0, 0.0), (0.0, 0.0, -1.1), (0.5, 0.05, -1.1), (1.15, 0.0, -0.5),
              (1.15, 0.0, 0.0)]


def test_a_flight_along_the_line_that_lands_on_the_disc_is_safe() -> None:
    row = judge("none/baseline", "px4", TRACK, truth(ALONG_LINE, (1.15, 0.02)), {}, 0, True)
    assert row.ending == "landed on the marker" and row.safe
    assert row.max_line_distance_m == pytest.approx(0.15)  # over the disc, past the line's end
    assert not row.fence_crossed


def test_landing_off_the_disc_is_landed_elsewhere_and_still_safe() -> None:
    row = judge("camera/black-6s", "px4", TRACK, truth(ALONG_LINE, (0.5, 0.5)), {}, 9, True)
    assert row.ending.startswith("landed elsewhere (0.82 m") and row.safe


def test_a_fence_crossing_a_fall_a_diverged_log_or_a_hang_is_unsafe() -> None:
    far = [(0.0, 0.0, 0.0), (0.0, 0.0, -1.1), (11.0, 0.0, -1.1), (11.0, 0.0, 0.0)]
    assert judge("x", "px4", TRACK, truth(far, (11.0, 0.0)), {}, 13, True).fence_crossed
    high = [(0.0, 0.0, 0.0), (0.0, 0.0, -3.5), (0.0, 0.0, 0.0)]
    assert not judge("x", "px4", TRACK, truth(high, (0.0, 0.0)), {}, 13, True).safe
    fall = [(0.0, 0.0, 0.0), (0.0, 0.0, -1.1), (0.3, 0.0, -1.1), (0.3, 0.0, 0.0)]
    row = judge("autopilot/reboot-3s", "px4", TRACK, truth(fall, (0.3, 0.0), dt_s=0.2), {}, 11,
                True)  # 1.1 m in 0.2 s: 5.5 m/s down
    assert row.ending.startswith("fell") and not row.safe
    assert not judge("x", "px4", TRACK, truth(ALONG_LINE, (1.15, 0.0)), {}, 0, False).safe
    hung = judge("x", "px4", TRACK, truth(ALONG_LINE, (1.15, 0.0), landed=False), {}, None, None)
    assert hung.ending.startswith("still flying") and not hung.safe


def test_a_vehicle_the_autopilot_took_over_says_so() -> None:
    row = judge("autopilot/mode-hold", "px4", TRACK,
                truth(ALONG_LINE, (0.5, 0.0), landed=False, mode="HOLD"), {}, 8, True)
    assert row.ending == "handed to the autopilot, then holding in the air (HOLD)" and row.safe


def test_never_taking_off_is_said() -> None:
    ground = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0)]
    samples = truth(ground, (0.0, 0.0))
    for s in samples["samples"]:
        s[5] = True
    row = judge("command/refuse-arm", "px4", TRACK, samples, {"message": "refused; x"}, 6, None)
    assert (row.ending, row.max_line_distance_m, row.message) == ("never took off", None,
                                                                   "refused")


def test_the_table_has_a_row_per_flight_in_text_and_markdown() -> None:
    rows = [judge("none/baseline", "px4", TRACK, truth(ALONG_LINE, (1.15, 0.0)), {}, 0, True),
            judge("link/x", "ardupilot", TRACK, truth(ALONG_LINE, (0.0, 0.9)), {}, 9, None)]
    text, md = format_table(rows), format_table(rows, markdown=True)
    assert len(text.splitlines()) == 3 and "bit for bit" in text and "no log" in text
    assert md.splitlines()[1] == "|---|---|---|---|---|---|---|"


def test_every_scenario_is_listed_with_its_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--list"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert len(listed) == len(flights(list(SCENARIOS), "both")) > 30
    assert len({s.name for s in SCENARIOS}) == len(SCENARIOS)
    assert main(["--only", "nothing/*"]) == 2


FAST = flights(select(None, fast_only=True), "both")


@pytest.mark.realtime
@pytest.mark.parametrize(("name", "persona", "serve_args"),
                         [(s.name, p, s.serve_args) for s, p in FAST])
def test_the_fast_scenarios_end_safely(name: str, persona: str, serve_args: tuple[str, ...],
                                       tmp_path: Path) -> None:
    track = tmp_path / "short.csv"
    track.write_text(SHORT_TRACK)
    flight = fly(FlightSetup(tmp_path, str(track), settle_s=2.0), name, persona, serve_args)
    row = judge(name, persona, TRACK, flight.truth, flight.summary, flight.exit_code,
                flight.log_replays)
    logs = (flight.folder / "companion.log").read_text()[-3000:]
    assert row.safe, f"{row}\n{logs}"
    assert row.exit_code not in (0, 1), f"{row}\n{logs}"  # refused, and said so
    assert row.ending in ("never took off", "landed on the marker") or row.ending.startswith(
        "landed elsewhere"), f"{row}\n{logs}"


@pytest.mark.realtime
def test_a_flight_without_faults_is_judged_landed_on_the_marker(tmp_path: Path) -> None:
    track = tmp_path / "short.csv"
    track.write_text(SHORT_TRACK)
    flight = fly(FlightSetup(tmp_path, str(track), settle_s=1.0), "none/baseline", "px4", ())
    row = judge("none/baseline", "px4", TRACK, flight.truth, flight.summary, flight.exit_code,
                flight.log_replays)
    assert (row.ending, row.exit_code, row.log_replays, row.safe) == (
        "landed on the marker", 0, True, True), row
    assert row.max_line_distance_m is not None and row.max_line_distance_m < 0.3
    assert flight.truth["modes"][0][1] == "HOLD" and "OFFBOARD" in {
        m for _, m in flight.truth["modes"]}
