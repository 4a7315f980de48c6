"""The link fault stage's statistics, pinned with a fixed seed over real MAVLink 2 packets, its
determinism, its parameter checks, the framer that cuts a TCP stream into packets, and the
usage errors of ``simbridge proxy``."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import all as mavlink2

from simbridge.cli.main import main
from simbridge.faults.framing import MavlinkFramer
from simbridge.faults.link_faults import LinkFaults, LinkFaultsError, LinkFaultStage, Outage

N = 10_000
PERIOD_S = 0.02  # a 50 Hz stream, the companion's setpoint rate


def _packets(n: int) -> list[bytes]:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []
    for i in range(n):
        mav.seq = i % 256
        out.append(mav.heartbeat_encode(2, 12, 0, i, 4).pack(mav))
    return out


PACKETS = _packets(N)


def _run(faults: LinkFaults, seed: int = 7) -> tuple[LinkFaultStage, list[tuple[float, bytes]]]:
    stage = LinkFaultStage(faults, seed)
    for i, p in enumerate(PACKETS):
        stage.push(p, i * PERIOD_S)
    return stage, stage.pop_due(float("inf"))


def _parsed(data: bytes) -> list[mavlink2.MAVLink_message]:
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    return [m for m in mav.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


@pytest.mark.parametrize("burst", [None, 5.0])
def test_loss_share_over_10000_packets_is_the_one_asked(burst: float | None) -> None:
    stage, out = _run(LinkFaults(loss_pct=30, burst_packets=burst))
    assert 0.28 <= stage.stats.lost / N <= 0.32
    assert len(out) == N - stage.stats.lost == stage.stats.delivered


def test_bursts_last_as_long_as_asked() -> None:
    stage = LinkFaultStage(LinkFaults(loss_pct=30, burst_packets=5), 3)
    for i, p in enumerate(PACKETS):
        stage.push(p, i * PERIOD_S)
    kept = {bytes(p) for _, p in stage.pop_due(float("inf"))}
    lost = [p not in kept for p in PACKETS]
    bursts = sum(1 for i, x in enumerate(lost) if x and (i == 0 or not lost[i - 1]))
    assert 4.5 <= sum(lost) / bursts <= 5.5
    independent, _ = _run(LinkFaults(loss_pct=30))
    assert independent.stats.lost == pytest.approx(stage.stats.lost, rel=0.1)


def test_delays_stay_within_delay_plus_minus_jitter_and_keep_the_order() -> None:
    _, out = _run(LinkFaults(delay_ms=40, jitter_ms=30))
    sent = {p: i * PERIOD_S for i, p in enumerate(PACKETS)}
    delays_ms = [(t - sent[p]) * 1000 for t, p in out]
    assert len(out) == N
    assert min(delays_ms) >= 10 - 1e-9 and max(delays_ms) <= 70 + 1e-9
    assert 35 <= sum(delays_ms) / N <= 50  # order kept: a packet waits for the one ahead
    assert [p for _, p in out] == PACKETS


def test_duplicates_arrive_twice() -> None:
    stage, out = _run(LinkFaults(duplicate_pct=2))
    assert 0.015 <= stage.stats.duplicated / N <= 0.025
    assert len(out) == N + stage.stats.duplicated
    assert len({p for _, p in out}) == N


def test_reordered_packets_arrive_after_the_next_one() -> None:
    stage, out = _run(LinkFaults(reorder_pct=2, delay_ms=5))
    assert 0.015 <= stage.stats.reordered / N <= 0.025
    index = {p: i for i, p in enumerate(PACKETS)}
    order = [index[p] for _, p in out]
    swaps = [i for i in range(len(order) - 1) if order[i] > order[i + 1]]
    assert swaps and all(order[i] == order[i + 1] + 1 for i in swaps)
    assert sorted(order) == list(range(len(order)))


def test_a_held_packet_comes_out_alone_when_nothing_overtakes_it() -> None:
    stage = LinkFaultStage(LinkFaults(reorder_pct=100), 0)
    stage.push(PACKETS[0], 1.0)
    assert stage.pop_due(1.1) == []
    due = stage.next_due_s()
    assert due is not None and 1.0 < due <= 1.3
    assert stage.pop_due(due) == [(due, PACKETS[0])]


def test_corrupted_packets_fail_the_crc() -> None:
    stage, out = _run(LinkFaults(corrupt_pct=1))
    assert 0.007 <= stage.stats.corrupted / N <= 0.013
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    sent = set(PACKETS)
    bad = [p for _, p in out if p not in sent]
    assert len(bad) == stage.stats.corrupted
    for p in bad:
        assert len(p) == len(PACKETS[0])
        msgs = mav.parse_buffer(p) or []
        assert [m.get_type() for m in msgs] == ["BAD_DATA"]
        assert "invalid MAVLink CRC" in msgs[0].reason
    assert len(_parsed(b"".join(p for _, p in out))) == N - stage.stats.corrupted


def test_outages_drop_everything_inside_them() -> None:
    outage = Outage(start_s=12, duration_s=3)
    stage, out = _run(LinkFaults(delay_ms=40, outages=(outage,)))
    assert not any(outage.covers(t) for t, _ in out)
    sent = {p: i * PERIOD_S for i, p in enumerate(PACKETS)}
    assert not any(12 <= sent[p] < 15 for _, p in out)
    assert stage.stats.in_outage == pytest.approx(3 / PERIOD_S, abs=3)


def test_the_same_seed_gives_the_same_output_and_another_seed_does_not() -> None:
    faults = LinkFaults(loss_pct=30, burst_packets=5, delay_ms=40, jitter_ms=30,
                        duplicate_pct=2, reorder_pct=2, corrupt_pct=1)
    a, b, c = _run(faults, 11)[1], _run(faults, 11)[1], _run(faults, 12)[1]
    assert a == b
    assert a != c


def test_due_packets_come_out_only_when_due() -> None:
    stage = LinkFaultStage(LinkFaults(delay_ms=40), 0)
    stage.push(PACKETS[0], 0.0)
    assert stage.next_due_s() == pytest.approx(0.04)
    assert stage.pop_due(0.039) == []
    assert stage.pop_due(0.04) == [(pytest.approx(0.04), PACKETS[0])]
    assert stage.next_due_s() is None


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"loss_pct": 101}, "loss_pct must be a percentage in 0..100, got 101"),
    ({"corrupt_pct": float("nan")}, "corrupt_pct must be a percentage in 0..100"),
    ({"delay_ms": -1}, "delay_ms must be in 0..3600000 ms, got -1"),
    ({"jitter_ms": float("inf")}, "jitter_ms must be in 0..3600000 ms"),
    ({"burst_packets": 0.5}, "burst_packets must be >= 1, got 0.5"),
    ({"loss_pct": 90, "burst_packets": 2}, "bursts of 2 with at least one packet between"),
])
def test_parameters_out_of_range_say_which_and_why(kwargs: dict[str, object],
                                                   message: str) -> None:
    with pytest.raises(LinkFaultsError) as err:
        LinkFaults(**kwargs)  # type: ignore[arg-type]
    assert message in str(err.value)


def test_an_outage_out_of_range_says_why() -> None:
    with pytest.raises(LinkFaultsError, match="outage start_s must be finite and >= 0, got -1"):
        Outage(-1, 3)
    with pytest.raises(LinkFaultsError, match="outage duration_s must be finite and > 0"):
        Outage(12, 0)


def test_the_framer_cuts_a_stream_into_whole_packets_whatever_the_chunks() -> None:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.signing.secret_key = bytes(32)
    mav.signing.sign_outgoing = True
    signed = mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav)
    v1 = bytes.fromhex("fe09000101000000000002030351047c1c")
    stream = PACKETS[0] + b"junk" + signed + v1 + PACKETS[1]
    framer = MavlinkFramer()
    pieces = [p for i in range(0, len(stream), 7) for p in framer.feed(stream[i:i + 7])]
    assert b"".join(pieces) == stream
    assert PACKETS[0] in pieces and signed in pieces and v1 in pieces and PACKETS[1] in pieces


ENDS = ["--between", "udpin:127.0.0.1:14540", "udpout:127.0.0.1:14541"]


@pytest.mark.parametrize(("argv", "message"), [
    (["proxy", "--between", "udpin:127.0.0.1:14540", "/dev/ttyUSB0,57600"],
     "the proxy's ends are udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT, tcp:HOST:PORT"),
    (["proxy", "--between", "udpin:127.0.0.1:99999", "tcp:127.0.0.1:5760"],
     "port 99999 is not in 0..65535"),
    (["proxy", *ENDS, "--loss", "120"],
     "argument --loss: loss_pct must be a percentage in 0..100, got 120.0"),
    (["proxy", *ENDS, "--jitter", "nan"], "argument --jitter: jitter_ms must be in 0..3600000"),
    (["proxy", *ENDS, "--burst", "0"], "argument --burst: burst_packets must be >= 1, got 0.0"),
    (["proxy", *ENDS, "--outage", "12"], "'12' is not START:DURATION in seconds, e.g. 12:3"),
    (["proxy", *ENDS, "--outage", "12:-3"], "outage duration_s must be finite and > 0"),
    (["proxy", *ENDS, "--duration", "0"], "argument --duration: must be a finite number > 0"),
])
def test_a_bad_proxy_option_is_a_usage_error(argv: list[str], message: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    assert message in capsys.readouterr().err


def test_a_loss_the_bursts_cannot_reach_is_refused_before_opening_anything(
        caplog: pytest.LogCaptureFixture) -> None:
    assert main(["proxy", *ENDS, "--loss", "90", "--burst", "2"]) == 2
    assert "loss_pct 90 needs bursts longer than 2 packets" in caplog.text
