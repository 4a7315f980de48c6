"""MAVLink 2 signing, for the companion's pymavlink link and simbridge's links alike
(docs/mavlink.md, Signing): the 32-byte secret key and the signing timestamp.

The key comes from ``--signing-key FILE`` or ``$REDLINE_SIGNING_KEY`` (a file, or the key as 64
hex digits). A file holds exactly 32 raw bytes, or 64 hex digits (whitespace around them is
allowed); an all-zero key is refused (SETUP_SIGNING uses it to switch signing off). Timestamps
count 10 us since 2015-01-01 UTC, start at the wall clock and never go back: a receiver rejects a
new stream more than a minute behind its own time, so a link sending only pymavlink's +1 per
packet falls behind a peer started a minute later.
"""

from __future__ import annotations

import argparse
import os
import string
import time
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20.all import mavlink_map

KEY_ENV = "REDLINE_SIGNING_KEY"
KEY_BYTES = 32  # MAVLink 2 signing: a 32-byte secret
_EPOCH_2015_S = 1420070400  # MAVLink 2 signing: timestamps start at 2015-01-01 00:00 UTC
_TICKS_PER_S = 100_000  # in units of 10 us
_REFUSED = "Invalid signature"  # pymavlink's BAD_DATA reason for a packet it refuses
_READ_LIMIT = 256  # bytes read of a key file: enough to tell a key from something else


class SigningKeyError(ValueError):
    """A signing key that cannot be used (the message says where it came from and why)."""


def read_signing_key(source: str) -> bytes:
    """The key named by ``source``: a key file, or, from the environment, 64 hex digits."""
    from_env = source == os.environ.get(KEY_ENV)
    key = _hex_key(source) if from_env else None
    if key is not None:
        return _checked(key, f"${KEY_ENV}")
    where = f"${KEY_ENV} file {source!r}" if from_env else f"key file {source!r}"
    try:
        with Path(source).open("rb") as f:
            raw = f.read(_READ_LIMIT)
    except OSError as exc:
        text = source.strip()
        if from_env and all(c in string.hexdigits for c in text):  # a mistyped key: no echo
            raise SigningKeyError(f"${KEY_ENV} holds {len(text)} hex digits, not "
                                  f"{2 * KEY_BYTES}, and names no file") from None
        raise SigningKeyError(f"{where}: {exc.strerror or exc}") from None
    key = raw if len(raw) == KEY_BYTES else _hex_key(raw.decode("ascii", "replace"))
    if key is None:
        size = f"{len(raw)}{'+' if len(raw) == _READ_LIMIT else ''}"
        raise SigningKeyError(f"{where} holds {size} bytes: want exactly {KEY_BYTES} raw "
                              f"bytes or {2 * KEY_BYTES} hex digits")
    return _checked(key, where)


def _hex_key(text: str) -> bytes | None:
    text = text.strip()
    if len(text) == 2 * KEY_BYTES and all(c in string.hexdigits for c in text):
        return bytes.fromhex(text)
    return None


def _checked(key: bytes, where: str) -> bytes:
    if not any(key):
        raise SigningKeyError(f"{where}: the all-zero key means 'no signing' in MAVLink")
    return key


def signing_timestamp(now_s: float) -> int:
    """The MAVLink 2 signing timestamp of Unix time ``now_s``."""
    return max(0, int((now_s - _EPOCH_2015_S) * _TICKS_PER_S))


def advance_timestamp(mav: Any) -> None:
    """Bring a signing pymavlink ``MAVLink``'s timestamp up to the wall clock (never back)."""
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp(time.time()))


def refusal(msg: Any) -> str | None:
    """What a BAD_DATA packet pymavlink refused for its signature was ("unsigned HEARTBEAT
    from 1/1"), or None when it was refused for something else."""
    if getattr(msg, "reason", None) != _REFUSED:
        return None
    data = bytes(msg.data)  # a whole packet: pymavlink checks signatures after the header
    v2 = data[0] == 0xFD
    sysid, compid = (data[5], data[6]) if v2 else (data[3], data[4])
    msg_id = int.from_bytes(data[7:10], "little") if v2 else data[5]
    kind = getattr(mavlink_map.get(msg_id), "msgname", f"message {msg_id}")
    signed = "wrongly signed" if v2 and data[2] & 1 else "unsigned"
    return f"{signed} {kind} from {sysid}/{compid}"


def signing_key_arg(text: str) -> bytes:
    """An argparse type: the key of :func:`read_signing_key` (a usage error otherwise)."""
    try:
        return read_signing_key(text)
    except SigningKeyError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
