"""Link faults inside ``simbridge serve``: the proxy's relay between one of the vehicle's links
and the endpoint the user named.

The vehicle's link talks to a private loopback end of a :class:`~simbridge.faults.relay.Relay`
(UDP, or TCP when the user named a TCP endpoint); the relay's other end is the user's
endpoint, opened as the proxy would open it. Both directions get the faults, each with its
own stream from the seed; outages count from the relay's start. The relay runs in its own
thread until :meth:`InlineFaults.close`, which logs what each direction did.
"""

from __future__ import annotations

import logging
import threading

from simbridge.faults.endpoints import KINDS, Endpoint, EndpointError
from simbridge.faults.link_faults import LinkFaults
from simbridge.faults.relay import Relay

log = logging.getLogger(__name__)


class InlineFaults:
    """The relay for one link: give the vehicle's link :attr:`link_conn` instead of ``conn``."""

    def __init__(self, conn: str, faults: LinkFaults, seed: str) -> None:
        if conn.partition(":")[0] not in KINDS:
            raise EndpointError(f"{conn!r}: link faults need a {', '.join(KINDS)} endpoint")
        tcp = conn.startswith("tcp")
        inner = Endpoint(f"{'tcpin' if tcp else 'udpin'}:127.0.0.1:0")
        try:
            outer = Endpoint(conn)
        except EndpointError:
            inner.close()
            raise
        self.link_conn = f"{'tcp' if tcp else 'udpout'}:127.0.0.1:{inner.port}"
        self.relay = Relay(outer, inner, faults, seed)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.relay.run, args=(self._stop,),
                                        name=f"faults {conn}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        """Stop the relay, log what it did and close both ends."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        for d in self.relay.directions:
            log.info("link faults %s", d.summary())
        self.relay.a.close()
        self.relay.b.close()
