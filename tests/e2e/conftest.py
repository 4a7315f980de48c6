"""Fixtures of the end-to-end flights (tests/support/flights.py has what they fly with)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.support.flights import Processes


@pytest.fixture
def procs(tmp_path: Path) -> Iterator[Processes]:
    """The test's simbridge and companion processes; every child is stopped at teardown
    (companion first, then the simulator)."""
    p = Processes(tmp_path)
    try:
        yield p
    finally:
        p.children.stop_all()
