"""The files fuzz target: damaged flight logs into ``companion replay``, damaged and random
track CSVs into the track loader.

Flight logs start from the recordings in tests/data/*.mcap (or, installed without the tests, a
log this target cannot find: then only tracks), truncated or with bytes flipped; each replay
must end with exit 0 (identical), 1 (diverged, named) or 2 (damaged log, said why), never a
traceback. Track CSVs start from the built-in track, truncated, byte-flipped, rows shuffled,
values made extreme (NaN, inf, 1e308, long rows), or random bytes; each must load as a track
whose length and bounds are finite, or raise :class:`~simbridge.world.track.TrackError`.
"""

from __future__ import annotations

import contextlib
import io
import math
import random
from pathlib import Path

from companion import cli
from simbridge.world.track import TrackError, builtin_track, load_track_csv, track_to_csv

from .counts import Counts, Progress, judge, reason
from .mutate import damaged, flipped, truncated

RECORDINGS = Path(__file__).resolve().parents[2] / "tests" / "data"
_REPLAY_LIMIT_S = 60.0  # ours: the largest recording replays in about 10 s
_TRACK_LIMIT_S = 2.0  # ours: a track of 1000 strips loads in well under 0.1 s
_EXTREMES = ("nan", "inf", "-inf", "1e308", "-1e308", "1e30", "", "x", "0x10", "1_0", "9" * 400)


def files(seed: int, count: int, workdir: Path) -> Counts:
    """``count`` damaged track CSVs and ``count // 10`` (at least 4) damaged flight logs."""
    counts = Counts("files")
    rng = random.Random(seed)
    good = track_to_csv(builtin_track()).encode()
    progress = Progress("files (tracks)", count)
    for i in range(count):
        path = workdir / f"track-{i}.csv"
        path.write_bytes(_damaged_track(rng, good))
        _track_one(counts, path)
        path.unlink()
        progress(i + 1)
    logs = sorted(p for p in RECORDINGS.glob("*.mcap") if p.stat().st_size < 1 << 20)
    if not logs:
        counts.notes.append(f"no recordings in {RECORDINGS}: flight logs not fuzzed")
        return counts
    replays = max(4, count // 10)
    progress = Progress("files (flight logs)", replays)
    for i in range(replays):
        path = workdir / f"flight-{i}.mcap"
        path.write_bytes(_damaged_log(rng, rng.choice(logs).read_bytes()))
        _replay_one(counts, path)
        path.unlink()
        progress(i + 1)
    return counts


def _damaged_log(rng: random.Random, data: bytes) -> bytes:
    pick = rng.randrange(4)
    if pick == 0:  # cut anywhere (a flight killed mid-write, a copy cut short)
        return truncated(rng, data)
    if pick == 3:  # random bytes behind a real header
        return data[:rng.randrange(8, 200)] + rng.randbytes(rng.randrange(1, 1 << 16))
    return flipped(rng, data, rng.choice((1, 2, 10, 100)))


def _damaged_track(rng: random.Random, good: bytes) -> bytes:
    pick = rng.randrange(6)
    if pick <= 2:
        return damaged(rng, good)
    rows = good.decode().splitlines()
    if pick == 3:
        rng.shuffle(rows)
    else:  # values made extreme, rows repeated
        for _ in range(rng.randrange(1, 6)):
            i = rng.randrange(len(rows))
            cells = rows[i].split(",")
            cells[rng.randrange(len(cells))] = rng.choice(_EXTREMES)
            rows[i] = ",".join(cells)
        if pick == 5:
            rows = rows[:1] + rows[1:] * rng.randrange(1, 60)
    return "\n".join(rows).encode()


def _track_one(counts: Counts, path: Path) -> None:
    counts.sent["track CSVs"] += 1
    track = judge(counts, "track", lambda: load_track_csv(path), (TrackError,),
                  _TRACK_LIMIT_S)
    if track is not None:
        counts.seen["track CSVs that loaded"] += 1
        if not all(math.isfinite(v) for v in (track.length_m, *track.bounds())):
            counts.non_finite["tracks loaded with a non-finite length or bounds"] += 1


def _replay_one(counts: Counts, path: Path) -> None:
    counts.sent["flight logs"] += 1

    def replay() -> tuple[int, str]:
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            return cli.main(["replay", str(path)]), err.getvalue()

    done = judge(counts, "replay", replay, (), _REPLAY_LIMIT_S)  # no error is documented
    if done is None:
        return
    code, err = done
    if code == 2:
        text = (err.strip().splitlines() or ["(no message)"])[-1]
        text = text.removeprefix("companion replay: error: ")
        counts.errors[f"replay exit 2: {reason(text, 70)}"] += 1
    elif code in (0, 1):
        counts.seen[f"flight logs replayed, exit {code}"] += 1
    else:
        counts.crashes[f"replay exit {code}"] += 1
