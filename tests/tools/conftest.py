"""Fixtures of the tools' smoke tests."""

from __future__ import annotations

from pathlib import Path

import pytest

SHORT_TRACK = """\
strip_start,0.02,0.00,0.10
strip_end,1.00,0.00,0.10
marker,1.15,0.00,0.20
"""


@pytest.fixture
def short_track(tmp_path: Path) -> Path:
    """A track CSV named 'short': a 1 m straight line and the marker (about 13 s of mission)."""
    path = tmp_path / "short.csv"
    path.write_text(SHORT_TRACK)
    return path
