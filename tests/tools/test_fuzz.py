"""redline-fuzz: each target at a small count, against the real parts (UDP on 127.0.0.1, a
`python -m simbridge serve` process, HTTP, files), ends with no crash, hang or non-finite value
acted on; its options are checked like every tool's."""

from __future__ import annotations

from pathlib import Path

import pytest

from redline_tools.fuzz.main import main
from redline_tools.fuzz.run_target import RunParams, companion_run


def test_a_bad_count_or_target_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["frames", "--count", "0"], ["frames", "--count", "many"], ["nothing"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    assert "must be >= 1" in capsys.readouterr().err


@pytest.mark.realtime  # sockets, a simbridge serve process, an HTTP server, FFmpeg
@pytest.mark.parametrize(("target", "count"), [("companion-link", 1500),
                                               ("simbridge-serve", 1500),
                                               ("frames", 320), ("files", 40)])
def test_a_target_survives_its_fuzz(target: str, count: int,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main([target, "--count", str(count), "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{target}: sent ")
    assert "crashes 0, hangs 0, non-finite acted on 0" in out.splitlines()[0], out
    if target in ("companion-link", "simbridge-serve"):
        assert f"sent {2 * count} ({count} random datagrams, {count} MAVLink 2 packets)" in out
        assert "SET_POSITION_TARGET_LOCAL_NED sent by the companion" in out


@pytest.mark.realtime  # a companion run and a simbridge serve process, over UDP and HTTP
def test_a_companion_run_fuzzed_by_other_systems_ends_its_flight_cleanly(
        short_track: Path, tmp_path: Path) -> None:
    """One flight, every setpoint finite, no traceback, an exit code of its own (0 as a rule:
    landed on the marker; a machine loaded by other work may make it another mission ending)."""
    counts = companion_run(4, 1500, tmp_path, RunParams(track=str(short_track)))
    assert not counts.failed, counts.report()
    assert sum(counts.sent.values()) == 3000
    endings = [k for k in counts.seen if k.startswith("flights ended with exit")]
    assert len(endings) == 1 and counts.seen[endings[0]] == 1, counts.report()
    assert counts.seen["SET_POSITION_TARGET_LOCAL_NED sent by the companion"] > 50
