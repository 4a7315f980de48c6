"""``simbridge proxy`` between real processes: what it relays, byte for byte, and what it
reports; over TCP, losses are whole MAVLink packets."""

from __future__ import annotations

import socket
import subprocess
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import all as mavlink2

from tests.support.flights import Processes, assert_landed_on_marker
from tests.support.ports import free_port
from tests.support.processes import PYTHON, tail, wait_for_line


def start_proxy(procs: Processes, a: str, b: str, *faults: str) -> tuple[
        subprocess.Popen[bytes], Path]:
    """``simbridge proxy --between A B FAULTS``, up once it logs its ends."""
    log = procs.tmp / "proxy.log"
    proc = procs.children.start([PYTHON, "-m", "simbridge", "proxy", "--between", a, b,
                                 *faults], log)
    wait_for_line(log, "simbridge proxy ", proc, timeout_s=15)
    return proc, log


def stopped_log(proc: subprocess.Popen[bytes], log: Path) -> str:
    """SIGTERM the proxy; its log once it exited 0."""
    proc.terminate()
    assert proc.wait(timeout=5) == 0, tail(log)
    return log.read_text()


def _heartbeats(n: int) -> list[bytes]:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    return [mav.heartbeat_encode(2, 12, 0, i, 4).pack(mav) for i in range(n)]


def _signed_and_unknown() -> list[bytes]:
    """A signed HEARTBEAT and a frame of a message id no dialect knows (CRC-valid framing)."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.signing.secret_key = bytes(range(32))
    mav.signing.sign_outgoing = True
    signed = mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav)
    unknown = bytes([0xFD, 3, 0, 0, 7, 1, 1, 0x39, 0x30, 0x00, 1, 2, 3, 0xAB, 0xCD])
    return [signed, unknown]


def _udp(port: int = 0) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.settimeout(2)
    return s


@pytest.mark.realtime
def test_udp_both_ways_byte_for_byte_and_counted_on_sigterm(procs: Processes) -> None:
    inbound, outbound = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)
    with _udp() as vehicle, _udp(outbound) as companion:
        proc, log = start_proxy(procs, f"udpin:127.0.0.1:{inbound}",
                                f"udpout:127.0.0.1:{outbound}")
        packets = _heartbeats(18) + _signed_and_unknown()  # all passed on as they came
        for p in packets:
            vehicle.sendto(p, ("127.0.0.1", inbound))
        got = [companion.recvfrom(1024) for _ in packets]
        assert [d for d, _ in got] == packets
        for p in packets[:5]:  # the answers go to whoever sent to the udpin end
            companion.sendto(p, got[0][1])
        assert [vehicle.recv(1024) for _ in range(5)] == packets[:5]
    text = stopped_log(proc, log)
    assert "SIGTERM: stopping" in text
    assert (f"udpin:127.0.0.1:{inbound} -> udpout:127.0.0.1:{outbound}: 20 received, "
            "20 delivered, 0 lost") in text
    assert "-> udpin" in text and ": 5 received, 5 delivered" in text


@pytest.mark.realtime
def test_tcp_stream_is_relayed_whole_and_the_losses_are_whole_packets(
        procs: Processes) -> None:
    upstream = socket.create_server(("127.0.0.1", 0))
    up_port, down_port = upstream.getsockname()[1], free_port()
    proc, log = start_proxy(procs, f"tcp:127.0.0.1:{up_port}", f"tcpin:127.0.0.1:{down_port}",
                            "--loss", "30", "--seed", "3")
    packets = _heartbeats(300)
    with upstream, socket.create_connection(("127.0.0.1", down_port), timeout=5) as client:
        upstream.settimeout(5)
        vehicle, _ = upstream.accept()
        with vehicle:
            stream = b"".join(packets)
            for i in range(0, len(stream), 7):  # chunks that cut packets apart
                vehicle.sendall(stream[i:i + 7])
            mav = mavlink2.MAVLink(None)
            received: list[mavlink2.MAVLink_message] = []
            client.settimeout(1)
            try:
                while len(received) < len(packets):
                    received += mav.parse_buffer(client.recv(4096)) or []
            except TimeoutError:
                pass
    assert all(m.get_type() == "HEARTBEAT" for m in received)  # no packet cut, none broken
    assert 0.6 * len(packets) < len(received) < 0.8 * len(packets)
    text = stopped_log(proc, log)
    assert f"300 received, {len(received)} delivered" in text


LOSSY = ("loss", "30", "delay", "40", "jitter", "30")  # the bar: 30 % loss, 40 +- 30 ms


@pytest.mark.realtime
def test_px4_lands_on_the_marker_through_the_proxy(procs: Processes) -> None:
    sim = procs.start_sim(procs.track())
    companion_port = free_port(socket.SOCK_DGRAM)
    start_proxy(procs, f"udpin:127.0.0.1:{sim.mavlink_port}",
                f"udpout:127.0.0.1:{companion_port}", "--seed", "1",
                *(f"--{v}" if i % 2 == 0 else v for i, v in enumerate(LOSSY)))
    run = procs.run_companion("--connect", f"udpin:127.0.0.1:{companion_port}", "--no-log",
                              timeout_s=90)
    assert_landed_on_marker(run, sim)


@pytest.mark.realtime
def test_ardupilot_lands_on_the_marker_through_the_link_faults_of_serve(
        procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "ardupilot", "--seed", "1",
                          *(f"--link-{v}" if i % 2 == 0 else v for i, v in enumerate(LOSSY)))
    run = procs.run_companion("--connect", sim.connect, "--no-log", timeout_s=90)
    assert_landed_on_marker(run, sim)
    stopped = sim.proc
    stopped.terminate()
    assert stopped.wait(timeout=10) == 0, sim.log()
    text = sim.log_path.read_text()
    lost = [int(line.split(" lost")[0].rsplit(" ", 1)[1])
            for line in text.splitlines() if "simbridge.faults.inline: link faults" in line]
    assert len(lost) == 2 and min(lost) > 0, text  # both directions lost packets
