"""``simbridge proxy``: a bad radio between two MAVLink endpoints, on purpose.

Relays raw MAVLink bytes between A and B (udpin, udpout, tcpin or tcp, as pymavlink spells
them), losing, delaying, duplicating, reordering and corrupting packets and cutting the link
for outages, in both directions, each direction with its own random stream from --seed (the
same seed, the same faults). Bytes are never re-encoded: signed and unknown messages pass.

Example: PX4 (or ``simbridge serve``) sends to 14540; the companion listens on 14541:

    simbridge proxy --between udpin:127.0.0.1:14540 udpout:127.0.0.1:14541 \\
        --loss 30 --burst 5 --delay 40 --jitter 30 --duplicate 2 --reorder 2 --corrupt 1 \\
        --outage 12:3
    companion run --connect udpin:127.0.0.1:14541

On exit (Ctrl-C, SIGTERM or --duration) it logs, per direction, what it received, delivered,
lost, dropped in outages, duplicated, reordered and corrupted. Exit code 0 after a clean stop,
2 for a configuration error (bad option, taken port).
"""

from __future__ import annotations

import argparse
import logging
import threading
from contextlib import ExitStack, closing

from simbridge.cli.link_fault_options import add_link_fault_arguments, link_faults_from
from simbridge.cli.options import add_duration_argument, connection_arg, stop_on_signals
from simbridge.faults.endpoints import KINDS, Endpoint, EndpointError
from simbridge.faults.link_faults import LinkFaultsError
from simbridge.faults.relay import Relay

log = logging.getLogger(__name__)


def endpoint_arg(text: str) -> str:
    """An argparse type: a udpin, udpout, tcpin or tcp connection string with a valid port."""
    conn = connection_arg(text)
    if conn.partition(":")[0] not in KINDS:
        raise argparse.ArgumentTypeError(
            f"{text!r}: the proxy's ends are {', '.join(k + ':HOST:PORT' for k in KINDS)}")
    return conn


def add_proxy_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``simbridge proxy``."""
    parser.add_argument("--between", nargs=2, metavar=("A", "B"), type=endpoint_arg,
                        required=True,
                        help="the two ends, e.g. udpin:127.0.0.1:14540 udpout:127.0.0.1:14541 "
                        "(udpin listens and answers the last sender, udpout sends there, tcpin "
                        "serves one client at a time, tcp connects and reconnects)%(default).0s")
    g = parser.add_argument_group("faults (each direction on its own; default: none)")
    add_link_fault_arguments(g, "", "the proxy starts")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the faults (the same seed, the same faults)")
    add_duration_argument(parser)


def run_proxy(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    """Relay until stopped; 0 on a clean stop, 2 on a configuration error."""
    stop = stop if stop is not None else threading.Event()
    with ExitStack() as stack:
        try:
            faults = link_faults_from(args, "")
            a, b = (stack.enter_context(closing(Endpoint(conn))) for conn in args.between)
        except (LinkFaultsError, EndpointError) as exc:
            log.error("simbridge proxy: %s", exc)
            return 2
        relay = Relay(a, b, faults, args.seed)
        log.info("simbridge proxy %s <-> %s, seed %d: %s", a.name, b.name, args.seed, faults)
        with stop_on_signals(stop):
            ran_s = relay.run(stop, args.duration)
        log.info("stopped after %.1f s", ran_s)
        for d in relay.directions:
            log.info("%s", d.summary())
    return 0
