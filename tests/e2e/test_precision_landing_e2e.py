"""``companion run --precision-landing`` against ``simbridge serve`` (real processes, real time):
the descent handed to the PX4 and ArduPilot personas' precision landing, through both drivers,
on the default track, scored on the truth (``--metrics-json``); and targets that stop
mid-descent (``--drop-landing-target-after``), which each autopilot handles its own way
(docs/mavlink.md, "Precision landing")."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.support.flights import Processes, Sim, assert_landed_on_marker

DEFAULT_TRACK = Path("mathworks_default")
PLND = ("--param", "PLND_ENABLED=1", "--param", "PLND_TYPE=1")


def _fly(procs: Processes, persona: str, driver: str, *sim_args: str,
         track: Path = DEFAULT_TRACK) -> tuple[Sim, dict[str, object], str, int]:
    """One flight: (sim, truth metrics, companion log, exit code)."""
    metrics_path = procs.tmp / "metrics.json"
    extra = PLND if persona == "ardupilot" else ()
    sim = procs.start_sim(track, persona, "--metrics-json", str(metrics_path), *extra, *sim_args)
    run = procs.run_companion("--connect", sim.connect, "--driver", driver, "--no-log",
                              "--precision-landing", "--max-time", "120", timeout_s=150)
    sim.proc.terminate()
    assert sim.proc.wait(timeout=10) == 0, sim.log()
    return sim, json.loads(metrics_path.read_text()), run.log(), run.returncode


@pytest.mark.realtime
@pytest.mark.parametrize("persona", ["px4", "ardupilot"])
@pytest.mark.parametrize("driver", ["pymavlink", "mavsdk"])
def test_the_autopilots_precision_landing_lands_on_the_marker(procs: Processes, persona: str,
                                                               driver: str) -> None:
    sim, metrics, log, code = _fly(procs, persona, driver)
    assert code == 0, f"{log}\n{sim.log()}"
    assert "descent handed to the autopilot's precision landing" in log
    text = sim.log_path.read_text()  # the autopilot landed on the targets, none lost before
    down = text.index("Landing detected")
    if persona == "ardupilot":
        lost = text.find("PrecLand: Target Lost")
        assert "PrecLand: Target Found" in text[:down] and (lost == -1 or lost > down), text
    else:
        assert "Lost landing target" not in text and "Climbing to search" not in text, text
    print(f"precision landing {persona}/{driver}: landing error {metrics['landing_error_m']} m")
    assert metrics["landing_error_m"] < 0.02, metrics  # type: ignore[operator]


@pytest.mark.realtime
def test_px4_targets_stopping_mid_descent_search_then_land_normally(procs: Processes) -> None:
    """13 targets (2.6 s at 5 Hz) take PX4 past its 2 s over the target, into the descent;
    PLD_BTOUT later it has lost the target above PLD_FAPPR_ALT: it holds, searches at
    PLD_SRCH_ALT for PLD_SRCH_TOUT, then lands normally where it is."""
    sim, metrics, log, code = _fly(
        procs, "px4", "pymavlink", "--drop-landing-target-after", "13",
        "--param", "PLD_BTOUT=0.5", "--param", "PLD_SRCH_ALT=1.5",
        "--param", "PLD_SRCH_TOUT=2", "--param", "PLD_MAX_SRCH=1")
    text = sim.log_path.read_text()
    assert "LANDING_TARGET dropped from the 14-th of the precision landing on" in text
    assert "Climbing to search altitude." in text and "Falling back to normal land." in text
    assert code == 0 and metrics["success"] is True, f"{log}\n{sim.log()}"


@pytest.mark.realtime
def test_ardupilot_targets_stopping_mid_descent_land_without_them(procs: Processes) -> None:
    """None heard once LAND began: ArduPilot keeps the target 2 s, then says it lost it and,
    with no rangefinder to say the target should be in view, goes on landing where it is."""
    sim, metrics, log, code = _fly(procs, "ardupilot", "pymavlink",
                                   "--drop-landing-target-after", "0")
    text = sim.log_path.read_text()
    assert "PrecLand: Target Lost" in text
    assert text.index("PrecLand: Target Lost") < text.index("Landing detected")
    assert code == 0 and metrics["success"] is True, f"{log}\n{sim.log()}"


@pytest.mark.realtime
@pytest.mark.parametrize("driver", ["pymavlink", "mavsdk"])
def test_ardupilot_without_plnd_set_is_landed_by_the_companion(procs: Processes,
                                                               driver: str) -> None:
    """PLND_ENABLED 0 (ArduPilot's default): the companion reads it, says so, lands itself."""
    sim = procs.start_sim(procs.track(), "ardupilot")
    run = procs.run_companion("--connect", sim.connect, "--driver", driver, "--no-log",
                              "--precision-landing", "--max-time", "90", timeout_s=120)
    assert_landed_on_marker(run, sim)
    assert "PLND_ENABLED is 0, not 1" in run.log() and "the companion lands itself" in run.log()
    assert "precision landing" not in run.stdout
