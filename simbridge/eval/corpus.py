"""The scoreboard's track corpora (docs/design.md, "Scoreboard"): named sets of built-in tracks
plus seeded random tracks of a chosen difficulty, plus the user's own CSV files.

- ``standard``: the competition's default track, the hard tracks of
  :data:`~simbridge.world.track.HARD_TRACKS` and :data:`STANDARD_RANDOM` random tracks;
- ``default``: the competition's track alone; ``hard``: the hard tracks alone;
- ``random``: random tracks only (:data:`STANDARD_RANDOM` unless ``--random N`` says).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from simbridge.world.track import (
    HARD_TRACKS,
    RandomTrackParams,
    Track,
    TrackError,
    builtin_track,
    load_track_csv,
    random_track,
)

STANDARD_RANDOM = 10  # ours: random tracks in the standard corpus; keeps it a few minutes
# The built-in tracks of each corpus, and whether it takes random tracks by default.
CORPORA: dict[str, tuple[tuple[str, ...], bool]] = {
    "standard": (("mathworks_default", *HARD_TRACKS), True),
    "default": (("mathworks_default",), False),
    "hard": (HARD_TRACKS, False),
    "random": ((), True),
}
DEFAULT_CORPUS = "standard"


@dataclass(frozen=True)
class CorpusSpec:
    """Which tracks to fly: a named corpus, its random tracks and the user's files."""

    corpus: str = DEFAULT_CORPUS
    random_tracks: int | None = None  # None: the corpus' own count (STANDARD_RANDOM or 0)
    difficulty: RandomTrackParams = field(default_factory=RandomTrackParams)
    track_files: tuple[str, ...] = ()


def random_difficulty(max_turn_deg: float | None = None, min_strip_m: float | None = None,
                      min_spacing_m: float | None = None) -> RandomTrackParams:
    """The generator's limits with the given ones changed (:class:`TrackError` if impossible)."""
    changes: dict[str, Any] = {}
    if max_turn_deg is not None:
        changes["max_turn_rad"] = math.radians(max_turn_deg)
    if min_strip_m is not None:
        changes["strip_length_min_m"] = min_strip_m
    if min_spacing_m is not None:
        changes["clearance_m"] = min_spacing_m
    return dataclasses.replace(RandomTrackParams(), **changes)


def corpus_tracks(spec: CorpusSpec) -> list[Track]:
    """The tracks of ``spec``, built-in first, then random (seeds 0..N-1), then the files;
    :class:`TrackError` for an unknown corpus or a file that does not parse."""
    if spec.corpus not in CORPORA:
        raise TrackError(f"unknown corpus {spec.corpus!r}; choose from {', '.join(CORPORA)}")
    names, takes_random = CORPORA[spec.corpus]
    count = spec.random_tracks
    if count is None:
        count = STANDARD_RANDOM if takes_random else 0
    tracks = [builtin_track(n) for n in names]
    tracks += [_named_random(seed, spec.difficulty) for seed in range(count)]
    tracks += [load_track_csv(path) for path in spec.track_files]
    _check_unique(tracks)
    return tracks


def _named_random(seed: int, difficulty: RandomTrackParams) -> Track:
    """``random-SEED``, with the difficulty in its name when it is not the generator's default
    (so that a row names its track unambiguously)."""
    track = random_track(seed, difficulty)
    if difficulty == RandomTrackParams():
        return track
    d = difficulty
    name = (f"random-{seed}-t{math.degrees(d.max_turn_rad):g}-l{d.strip_length_min_m:g}"
            f"-s{d.clearance_m:g}")
    return dataclasses.replace(track, name=name)


def _check_unique(tracks: Sequence[Track]) -> None:
    seen: set[str] = set()
    for t in tracks:
        if t.name in seen:
            raise TrackError(f"two tracks are called {t.name!r}: rename one of the files")
        seen.add(t.name)
