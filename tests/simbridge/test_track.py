"""Tracks: the competition CSV, the shipped default and the seeded generator."""

import math

import pytest

from simbridge.world.track import (
    TrackError,
    builtin_track,
    parse_track_csv,
    random_track,
    resolve_track,
    track_to_csv,
)


def test_default_track_is_the_competitions() -> None:
    t = builtin_track()
    assert len(t.strips) == 5
    assert t.length_m == pytest.approx(6.3, abs=0.01)
    assert t.marker.diameter_m == 0.20
    assert t.centreline_distance(0.0, 0.0) < 1e-9  # the drone starts on the line
    assert t.centreline_distance(-0.7, 0.05) == pytest.approx(0.05)


def test_csv_round_trip_and_resolve(tmp_path) -> None:  # type: ignore[no-untyped-def]
    t = random_track(7)
    path = tmp_path / "t.csv"
    path.write_text(track_to_csv(t))
    back = resolve_track(str(path))
    assert len(back.strips) == len(t.strips)
    assert back.marker.centre == pytest.approx(t.marker.centre, abs=1e-4)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("strip_start,0,0,0.1\nmarker,1,1,0.2\n", "no strip_end"),
        ("strip_start,0,0,0.1\nstrip_end,1,0,0.1\n", "no marker"),
        ("strip_start,0,zero,0.1\n", "row 1"),
        ("blob,0,0,0.1\n", "unknown kind"),
        ("strip_end,0,0,0.1\n", "without a strip_start"),
    ],
)
def test_bad_csv_names_the_problem(text: str, words: str) -> None:
    with pytest.raises(TrackError, match=words):
        parse_track_csv(text, "bad")


def test_unknown_track_name_lists_the_builtins() -> None:
    with pytest.raises(TrackError, match="mathworks_default"):
        resolve_track("no_such_track")


def test_random_tracks_obey_the_rules() -> None:
    for seed in range(40):
        t = random_track(seed)
        assert 3 <= len(t.strips) <= 8
        assert t.start == (0.0, 0.0)
        for a, b in zip(t.strips, t.strips[1:], strict=False):
            assert 0.4 - 1e-9 <= a.length_m <= 2.0 + 1e-9
            turn = abs((b.heading_rad - a.heading_rad + math.pi) % (2 * math.pi) - math.pi)
            assert turn <= math.radians(150) + 1e-9
        n0, n1, e0, e1 = t.bounds()
        assert n1 - n0 <= 4.0 and e1 - e0 <= 4.0
        gap = math.dist(t.strips[-1].end, t.marker.centre)
        assert 0.1 - 1e-9 <= gap <= 0.3 + 1e-9


def test_random_track_is_seeded() -> None:
    assert random_track(3) == random_track(3)
    assert random_track(3) != random_track(4)


def test_a_placed_track_is_where_the_camera_bridge_puts_it() -> None:
    """``Track.placed`` (flight_metrics --offset/--yaw) inverts the bridge's TrackPlacement."""
    import numpy as np

    from simbridge.follow.pose import TrackPlacement

    origin, yaw = (0.7, -1.2), math.radians(353.0)
    track = builtin_track()
    local = track.placed(origin, yaw)
    placement = TrackPlacement(origin, yaw)
    pairs = [(s.start, t.start) for s, t in zip(track.strips, local.strips, strict=True)]
    for here, there in [*pairs, (track.marker.centre, local.marker.centre)]:
        back, _ = placement.to_track((there[0], there[1], 0.0), np.eye(3))
        assert back[:2] == pytest.approx(here, abs=1e-12)
    east = track.placed((1.0, 2.0), math.radians(90.0)).strips[0]
    turn = math.remainder(east.heading_rad - track.strips[0].heading_rad, 2 * math.pi)
    assert turn == pytest.approx(math.pi / 2)  # yaw turns the track clockwise
