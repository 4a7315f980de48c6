"""MAVLink 2 signing without a socket: the key files and $REDLINE_SIGNING_KEY (read alike by the
companion and its simbridge twin), the timestamp, what a refused packet is called, and the
companion ignoring and counting it."""

from __future__ import annotations

import time
from pathlib import Path
from types import ModuleType

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

import redline_mavlink.signing as signing_module
from companion.adapters.pymavlink_connection import PymavlinkConnection
from companion.adapters.pymavlink_params import PymavlinkParams
from companion.cli import main
from tests.support.clock import SteppedClock

KEY = bytes(range(1, 33))
TWINS = pytest.mark.parametrize("signing", [signing_module], ids=["redline_mavlink"])


def _file(tmp_path: Path, content: bytes) -> str:
    path = tmp_path / "key"
    path.write_bytes(content)
    return str(path)


@TWINS
@pytest.mark.parametrize("content", [KEY, KEY.hex().encode() + b"\n", KEY.hex().upper().encode()])
def test_a_key_file_holds_32_raw_bytes_or_64_hex_digits(signing: ModuleType, tmp_path: Path,
                                                        content: bytes) -> None:
    assert signing.read_signing_key(_file(tmp_path, content)) == KEY


@TWINS
@pytest.mark.parametrize(("content", "error"), [
    (KEY[:31], "holds 31 bytes: want exactly 32 raw bytes or 64 hex digits"),
    (KEY.hex()[:-1].encode(), "holds 63 bytes"),
    (bytes(32), "all-zero key"),
    (b"x" * 1000, r"holds 256\+ bytes"),
])
def test_a_bad_key_file_is_named_with_what_is_wrong(signing: ModuleType, tmp_path: Path,
                                                    content: bytes, error: str) -> None:
    path = _file(tmp_path, content)
    with pytest.raises(signing.SigningKeyError, match=error) as exc:
        signing.read_signing_key(path)
    assert f"key file {path!r}" in str(exc.value)


@TWINS
def test_the_environment_holds_a_key_file_or_the_hex_key_never_echoed(
        signing: ModuleType, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _file(tmp_path, KEY)
    for value in (path, KEY.hex()):
        monkeypatch.setenv(signing.KEY_ENV, value)
        assert signing.read_signing_key(value) == KEY
    monkeypatch.setenv(signing.KEY_ENV, KEY.hex()[:40])
    with pytest.raises(signing.SigningKeyError, match=r"\$REDLINE_SIGNING_KEY holds 40 hex") as e:
        signing.read_signing_key(KEY.hex()[:40])
    assert KEY.hex()[:40] not in str(e.value)
    with pytest.raises(signing.SigningKeyError, match="No such file"):  # hex only from the env
        signing.read_signing_key(KEY.hex()[:62] + "ab")


def test_the_cli_refuses_a_bad_key_and_mavsdk_as_usage_errors(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run", "--signing-key", _file(tmp_path, b"short")])
    assert exc.value.code == 2 and "holds 5 bytes" in capsys.readouterr().err
    monkeypatch.setenv("REDLINE_SIGNING_KEY", KEY.hex())
    with pytest.raises(SystemExit) as exc:
        main(["run", "--driver", "mavsdk"])
    assert exc.value.code == 2
    assert "MAVSDK's Python API cannot sign" in capsys.readouterr().err


def _sender(timestamp: int) -> mav.MAVLink:
    sender = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    sender.signing.secret_key, sender.signing.sign_outgoing = KEY, True
    sender.signing.timestamp = timestamp
    return sender


def _receiver() -> mav.MAVLink:
    receiver = mav.MAVLink(None)
    receiver.robust_parsing = True
    receiver.signing.secret_key = KEY
    receiver.signing.timestamp = signing_module.signing_timestamp(time.time())
    return receiver


def _heartbeat(sender: mav.MAVLink) -> bytes:
    return bytes(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(sender))


def test_a_stream_two_minutes_behind_is_refused_until_its_timestamp_follows_the_clock() -> None:
    """Why every send advances the timestamp: pymavlink's +1 per packet lags the wall clock,
    and a receiver refuses a new stream a minute behind its own time."""
    assert signing_module.signing_timestamp(1420070400 + 1.5) == 150_000
    sender = _sender(signing_module.signing_timestamp(time.time() - 120))
    receiver = _receiver()
    assert [m.get_type() for m in receiver.parse_buffer(_heartbeat(sender)) or []] == ["BAD_DATA"]
    signing_module.advance_timestamp(sender)
    assert [m.get_type() for m in receiver.parse_buffer(_heartbeat(sender)) or []] == ["HEARTBEAT"]
    sender.signing.timestamp = ahead = sender.signing.timestamp + 10**9
    signing_module.advance_timestamp(sender)
    assert sender.signing.timestamp == ahead  # never back


def test_refused_packets_are_named_by_kind_and_sender_other_bad_data_is_not() -> None:
    receiver = _receiver()
    now = signing_module.signing_timestamp(time.time())
    wrong = _sender(now)
    wrong.signing.secret_key = bytes(reversed(KEY))
    unsigned = bytes(mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                     .pack(mav.MAVLink(None, srcSystem=9, srcComponent=191)))
    corrupt = bytearray(_heartbeat(_sender(now + 1)))
    corrupt[12] ^= 0xFF
    msgs = receiver.parse_buffer(unsigned + _heartbeat(wrong) + bytes(corrupt)) or []
    assert [signing_module.refusal(m) for m in msgs] == [
        "unsigned COMMAND_LONG from 9/191", "wrongly signed HEARTBEAT from 1/1", None]


def test_the_companion_ignores_and_counts_unsigned_telemetry() -> None:
    connection = PymavlinkConnection("udpin:127.0.0.1:14540", PymavlinkParams(), SteppedClock(),
                                     signing_key=KEY)
    receiver = _receiver()
    unsigned = _heartbeat(mav.MAVLink(None, srcSystem=1, srcComponent=1))
    for msg in receiver.parse_buffer(unsigned * 3) or []:
        connection._handle(msg)
    assert connection.refused == 3 and connection.kind is None  # no vehicle heard
