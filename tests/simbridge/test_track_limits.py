"""Hostile track files: oversized, too many strips, overlong rows, not text; clear errors, fast."""

from __future__ import annotations

from pathlib import Path

import pytest

from simbridge.world.track import (
    MAX_STRIPS,
    MAX_TRACK_CSV_BYTES,
    TrackError,
    load_track_csv,
    parse_track_csv,
)


def strips_csv(n: int) -> str:
    rows = ["kind,north_m,east_m,width_m"]
    for i in range(n):
        rows += [f"strip_start,{i * 0.01:.4f},0,0.1", f"strip_end,{i * 0.01 + 0.01:.4f},0,0.1"]
    return "\n".join([*rows, "marker,0,0,0.2"]) + "\n"


def test_the_largest_track_allowed_loads() -> None:
    assert len(parse_track_csv(strips_csv(MAX_STRIPS), "big").strips) == MAX_STRIPS


def test_one_strip_too_many_is_refused() -> None:
    with pytest.raises(TrackError, match=f"more than {MAX_STRIPS} strips"):
        parse_track_csv(strips_csv(MAX_STRIPS + 1), "big")


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path: Path) -> None:
    path = tmp_path / "huge.csv"
    path.write_text(strips_csv(40_000))
    assert path.stat().st_size > MAX_TRACK_CSV_BYTES
    with pytest.raises(TrackError, match="over 1024 KiB"):
        load_track_csv(path)


def test_an_overlong_row_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "row.csv"
    path.write_text("strip_start," + "1" * 500_000 + ",0,0.1\n")
    with pytest.raises(TrackError, match="a row is over"):
        load_track_csv(path)


def test_binary_is_not_a_track(tmp_path: Path) -> None:
    path = tmp_path / "bin.csv"
    path.write_bytes(b"\xff\xfe\x00kind")
    with pytest.raises(TrackError, match="not UTF-8"):
        load_track_csv(path)
