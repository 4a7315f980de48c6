"""Which listening addresses reach beyond this machine.

Every Redline server binds 127.0.0.1 unless told otherwise. A wildcard address (``0.0.0.0``,
``::`` or none) listens on every interface, so anyone on the network can reach the link; the
commands accept it and warn.
"""

from __future__ import annotations

WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::"})
LISTENING_KINDS = ("udpin", "udp", "tcpin")  # pymavlink's forms that bind a local address


def is_wildcard(host: str) -> bool:
    """Whether ``host`` names every interface of this machine."""
    return host.strip("[]") in WILDCARD_HOSTS


def listens_everywhere(conn: str) -> bool:
    """Whether the pymavlink connection string ``conn`` listens on every interface."""
    kind, sep, rest = conn.partition(":")
    return bool(sep) and kind in LISTENING_KINDS and is_wildcard(rest.rpartition(":")[0])


def wildcard_warning(what: str) -> str:
    """The warning for ``what`` (a link, a server) listening on every interface."""
    return (f"{what} listens on every interface: anyone on the network can reach it "
            "(bind 127.0.0.1 or one interface's address unless that is meant)")
