"""Damage done to good input: cut short, bits flipped, or replaced by random bytes."""

from __future__ import annotations

import random


def truncated(rng: random.Random, data: bytes) -> bytes:
    """``data`` cut at a random point (empty included)."""
    return data[:rng.randrange(len(data))] if data else data


def flipped(rng: random.Random, data: bytes, flips: int) -> bytes:
    """``data`` with ``flips`` random bits flipped."""
    out = bytearray(data)
    for _ in range(flips if out else 0):
        out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
    return bytes(out)


def damaged(rng: random.Random, data: bytes) -> bytes:
    """Truncated, 1-20 bits flipped, or as many random bytes, one of them."""
    pick = rng.randrange(3)
    if pick == 0:
        return truncated(rng, data)
    if pick == 1:
        return flipped(rng, data, rng.randrange(1, 21))
    return rng.randbytes(rng.randrange(len(data) + 1))
