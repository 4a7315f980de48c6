"""Fixtures of the simbridge tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.support.processes import Serve


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[Serve]:
    """``simbridge serve`` processes for one test; all stopped and their logs printed at
    teardown."""
    s = Serve(tmp_path)
    try:
        yield s
    finally:
        s.children.stop_all(grace_s=5.0)
    for path in sorted(tmp_path.glob("simbridge-*.log")):
        print(f"{path.name}:\n" + path.read_text()[-4000:])
