"""Property tests of the track CSV: what track_to_csv writes, parse_track_csv reads back."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from simbridge.world.track import Marker, Strip, Track, parse_track_csv, track_to_csv
from tests.support.strategies import finite, properties

# The CSV's grid: positions to 0.1 mm, widths to 1 cm (track_to_csv's precision).
ON_GRID = st.integers(-100_000, 100_000).map(lambda k: k / 10_000)
WIDTH_ON_GRID = st.integers(1, 100).map(lambda k: k / 100)


def tracks(coordinate: st.SearchStrategy[float],
           width: st.SearchStrategy[float]) -> st.SearchStrategy[Track]:
    point = st.tuples(coordinate, coordinate)
    strip = st.builds(Strip, point, point, width).filter(lambda s: s.length_m >= 1e-3)
    return st.builds(Track, st.text(min_size=1, max_size=12), st.lists(
        strip, min_size=1, max_size=8).map(tuple), st.builds(Marker, point, width))


@properties(200)
@given(tracks(ON_GRID, WIDTH_ON_GRID))
def test_a_track_on_the_csv_grid_reads_back_exactly(track: Track) -> None:
    assert parse_track_csv(track_to_csv(track), track.name) == track


@properties(200)
@given(tracks(finite(-10.0, 10.0), st.floats(0.01, 1.0)))
def test_any_track_reads_back_within_the_csv_precision_and_writes_the_same_text(
        track: Track) -> None:
    text = track_to_csv(track)
    back = parse_track_csv(text, track.name)
    assert len(back.strips) == len(track.strips)
    for got, want in zip(back.strips, track.strips, strict=True):
        assert math.dist(got.start, want.start) <= 1e-4 and math.dist(got.end, want.end) <= 1e-4
        assert abs(got.width_m - want.width_m) <= 0.005 + 1e-12
    assert math.dist(back.marker.centre, track.marker.centre) <= 1e-4
    assert track_to_csv(back) == text  # a second round changes nothing


@properties(100)
@given(tracks(ON_GRID, WIDTH_ON_GRID), st.data())
def test_comments_blank_lines_and_a_header_change_nothing(track: Track, data: st.DataObject
                                                          ) -> None:
    lines = track_to_csv(track).splitlines()
    for _ in range(data.draw(st.integers(0, 6))):
        at = data.draw(st.integers(0, len(lines)))
        lines.insert(at, data.draw(st.sampled_from(["", "   ", "# a comment", "  # indented"])))
    if data.draw(st.booleans()):
        lines.insert(0, "kind,north_m,east_m,width_m")
    assert parse_track_csv("\n".join(lines), track.name) == track
