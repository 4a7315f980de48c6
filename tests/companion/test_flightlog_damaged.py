"""A damaged flight log reads as a clear FlightLogError, never another exception."""

from __future__ import annotations

import random
from pathlib import Path

from companion.flightlog import FlightLogError, read_flight_log

RECORDING = Path(__file__).parent.parent / "data" / "straight.mcap"


def damaged(seed: int) -> bytes:
    """The recording with a run of its bytes (inside the compressed chunks) overwritten."""
    rng = random.Random(seed)
    data = bytearray(RECORDING.read_bytes())
    start = rng.randrange(1000, len(data) - 5000)
    length = rng.randint(1, 2000)
    data[start : start + length] = rng.randbytes(length)
    return bytes(data)


def test_corrupt_chunks_are_reported_as_damage(tmp_path: Path) -> None:
    errors = []
    for seed in range(20):
        path = tmp_path / f"flight-{seed}.mcap"
        path.write_bytes(damaged(seed))
        try:
            read_flight_log(path)
        except FlightLogError as exc:
            errors.append(str(exc))
    assert any("damaged near byte" in e for e in errors)
    assert all(str(tmp_path) in e for e in errors)  # each names the file
