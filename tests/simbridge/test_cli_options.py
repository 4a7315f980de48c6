"""simbridge's options refuse what cannot work with a usage error (exit 2), before opening
anything: ports out of range, MAVLink ids, numbers that are not finite."""

from __future__ import annotations

import pytest

from simbridge.cli.main import main


@pytest.mark.parametrize(("argv", "message"), [
    (["serve", "--mavlink", "udpout:127.0.0.1:99999"],
     "argument --mavlink: 'udpout:127.0.0.1:99999': port 99999 is not in 1..65535"),
    (["serve", "--gcs", "tcp:127.0.0.1:0"], "'tcp:127.0.0.1:0': port 0 is not in 1..65535"),
    (["serve", "--mavlink", "udpin:0.0.0.0"], "'udpin:0.0.0.0': want udpin:HOST:PORT"),
    (["serve", "--video-port", "99999"], "argument --video-port: port 99999 is not in 0..65535"),
    (["serve", "--sysid", "999"], "argument --sysid: 999 is not a MAVLink id (1..255)"),
    (["serve", "--duration", "nan"], "argument --duration: must be a finite number > 0, got nan"),
    (["serve", "--link-loss", "130"],
     "argument --link-loss: loss_pct must be a percentage in 0..100, got 130.0"),
    (["serve", "--link-outage", "5"], "argument --link-outage: '5' is not START:DURATION"),
    (["proxy", "--between", "udpin:127.0.0.1:1", "udpout:127.0.0.1:2", "--delay", "-1"],
     "argument --delay: delay_ms must be in 0..3600000 ms, got -1.0"),
    (["fly", "--max-time", "inf"], "argument --max-time: must be a finite number > 0, got inf"),
    (["camera", "--follow", "udpout:10.0.0.2:99999"], "port 99999 is not in 1..65535"),
    (["camera", "--follow", "tcp:127.0.0.1:5762", "--connect-timeout", "nan"],
     "argument --connect-timeout: must be a finite number > 0, got nan"),
    (["camera", "--follow", "tcp:127.0.0.1:5762", "--yaw", "inf"],
     "argument --yaw: must be a finite number, got inf"),
    (["camera", "--follow", "tcp:127.0.0.1:5762", "--sysid", "256"],
     "argument --sysid: 256 is not a MAVLink id (1..255)"),
])
def test_a_bad_option_is_a_usage_error(argv: list[str], message: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    assert message in capsys.readouterr().err


def test_a_nan_failsafe_timeout_is_refused_not_silently_disabled(
        caplog: pytest.LogCaptureFixture) -> None:
    assert main(["serve", "--offboard-loss-timeout", "nan", "--no-video"]) == 2
    assert "offboard_loss_timeout_s must be finite and > 0" in caplog.text


def test_a_truth_file_in_a_missing_folder_is_refused_before_flying(
        caplog: pytest.LogCaptureFixture) -> None:
    assert main(["serve", "--truth-out", "/nonexistent/truth.json", "--no-video"]) == 2
    assert "--truth-out /nonexistent/truth.json: no folder /nonexistent" in caplog.text
