"""The random-track generator's difficulty knob: every seed gives a valid track (no strip
touching a non-adjacent one, all inside the arena, the limits kept), at every difficulty."""

import math

import pytest

from simbridge.world.track import RandomTrackParams, TrackError, random_track
from tests.support.track_checks import check_valid, turns_rad

DIFFICULTIES = {
    "default": RandomTrackParams(),
    "sharp": RandomTrackParams(max_turn_rad=math.radians(170.0)),
    "hard": RandomTrackParams(max_turn_rad=math.radians(170.0), strip_length_min_m=0.2,
                              clearance_m=0.3),
}


@pytest.mark.parametrize("name", DIFFICULTIES)
def test_a_thousand_seeds_give_valid_tracks(name: str) -> None:
    p = DIFFICULTIES[name]
    for seed in range(1000):
        t = random_track(seed, p)
        check_valid(t)
        assert p.strips_min <= len(t.strips) <= p.strips_max
        assert t.start == (0.0, 0.0)
        assert all(p.strip_length_min_m - 1e-9 <= s.length_m <= p.strip_length_max_m + 1e-9
                   for s in t.strips)
        assert all(turn <= p.max_turn_rad + 1e-9 for turn in turns_rad(t))


def test_the_knob_reaches_the_hard_corners() -> None:
    """At 170 degrees some tracks turn sharper than the default's 150 ever does."""
    sharp = DIFFICULTIES["sharp"]
    assert max(max(turns_rad(random_track(s, sharp))) for s in range(100)) > math.radians(155)


@pytest.mark.parametrize(("change", "words"), [
    ({"max_turn_rad": math.radians(175)}, "largest turn"),
    ({"strip_length_min_m": 0.0}, "strip lengths"),
    ({"strip_length_min_m": 3.0}, "strip lengths"),
    ({"clearance_m": 0.05}, "spacing"),
    ({"strips_min": 0}, "strip counts"),
])
def test_impossible_difficulties_are_refused(change: dict[str, float], words: str) -> None:
    with pytest.raises(TrackError, match=words):
        RandomTrackParams(**change)  # type: ignore[arg-type]
