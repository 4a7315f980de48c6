"""redline-fuzz: each target at a small count, against the real parts (UDP on 127.0.0.1, a
`python -m simbridge serve` process, HTTP, files), ends with no crash, hang or non-finite value
acted on; its options are checked like every tool's."""

from __future__ import annotations

import pytest

from redline_tools.fuzz.main import main


def test_a_bad_count_or_target_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["frames", "--count", "0"], ["frames", "--count", "many"], ["nothing"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    assert "must be >= 1" in capsys.readouterr().err


@pytest.mark.realtime  # sockets, a simbridge serve process, an HTTP server, FFmpeg
@pytest.mark.parametrize(("target", "count"), [("companion-link", 2000),
                                               ("simbridge-serve", 2000),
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
