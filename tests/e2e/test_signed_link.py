"""MAVLink 2 signing between ``simbridge serve`` and ``companion run``, both ways: with the same
key the mission flies; a companion without the key, or with another, never takes off; a
companion with a key ignores a vehicle that does not sign."""

from __future__ import annotations

import pytest

from tests.support.flights import Processes, assert_landed_on_marker

NO_VEHICLE, COMMAND_REFUSED = 3, 6  # companion.runtime.outcome.ExitCode: the CLI's contract
IGNORED = "packets ignored for a missing or wrong signature"
pytestmark = pytest.mark.realtime


def _key(procs: Processes, name: str, byte: int) -> str:
    path = procs.tmp / name
    path.write_text(bytes([byte] * 32).hex() + "\n")
    return str(path)


def test_the_same_key_on_both_sides_flies_the_mission(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4", "--signing-key", _key(procs, "key", 7))
    procs.children.env["REDLINE_SIGNING_KEY"] = bytes([7] * 32).hex()  # the key itself
    run = procs.run_companion("--connect", sim.connect, "--max-time", "60")
    assert_landed_on_marker(run, sim)
    sim_log = sim.log_path.read_text()
    assert "signed as link 0" in sim_log and "refused" not in sim_log


def test_a_companion_without_the_key_is_refused_and_stays_on_the_ground(
        procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4", "--signing-key", _key(procs, "key", 7))
    run = procs.run_companion("--connect", sim.connect, "--camera", sim.video_url)
    assert run.returncode == COMMAND_REFUSED, f"{run.stdout}\n{run.log()}"
    assert "ARM_DISARM refused: no COMMAND_ACK" in run.stdout
    assert "the vehicle signs its packets" in run.stdout
    assert "refused unsigned " in sim.log_path.read_text()  # its first packet, from 1/191
    assert run.summary.get("touchdown_ne_m") is None


def test_a_companion_with_another_key_never_hears_the_vehicle(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4", "--signing-key", _key(procs, "key", 7))
    run = procs.run_companion("--connect", sim.connect, "--signing-key",
                              _key(procs, "other", 8), "--connect-timeout", "3")
    assert run.returncode == NO_VEHICLE, f"{run.stdout}\n{run.log()}"
    assert IGNORED in run.stdout
    assert "refused wrongly signed HEARTBEAT from 1/191" in sim.log_path.read_text()


def test_a_signing_companion_ignores_an_unsigned_vehicle(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    run = procs.run_companion("--connect", sim.connect, "--signing-key", _key(procs, "key", 7),
                              "--connect-timeout", "3")
    assert run.returncode == NO_VEHICLE, f"{run.stdout}\n{run.log()}"
    assert IGNORED in run.stdout and "ignored unsigned" in run.log()

