"""The scoreboard's tables: one per condition, one row per preset, from the missions' rows
(docs/design.md, "Scoreboard").

- success: successes / missions, with the 95 % Wilson score interval (Wilson 1927; it stays
  inside [0, 1] and is honest at 0/n and n/n, unlike the normal approximation);
- T_s: median and 90th percentile of the successful missions' mission time;
- path error: the mean of the missions' mean path error, and the largest of their max;
- landing error: the median over the missions that touched down;
- failures: each failure kind counted.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from simbridge.eval.missions import Row

Z_95 = 1.959964  # the normal quantile of a two-sided 95 % interval


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion; (0, 1) when n is 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class PresetSummary:
    """One line of a condition's table."""

    preset: str
    missions: int
    successes: int
    interval: tuple[float, float]
    time_median_s: float | None
    time_p90_s: float | None
    path_error_mean_m: float | None
    path_error_max_m: float | None
    landing_error_median_m: float | None
    failures: dict[str, int]


def summarise(rows: Sequence[Row]) -> dict[str, list[PresetSummary]]:
    """Each condition's preset lines, conditions and presets in their first rows' order."""
    groups: dict[str, dict[str, list[Row]]] = {}
    for r in rows:
        groups.setdefault(r["condition"], {}).setdefault(r["preset"], []).append(r)
    return {c: [_preset(p, rs) for p, rs in by_preset.items()] for c, by_preset in groups.items()}


def _preset(preset: str, rows: list[Row]) -> PresetSummary:
    wins = [r for r in rows if r["success"]]
    times = [r["mission_time_s"] for r in wins if r["mission_time_s"] is not None]
    means = [r["path_error_mean_m"] for r in rows if r["path_error_mean_m"] is not None]
    maxes = [r["path_error_max_m"] for r in rows if r["path_error_max_m"] is not None]
    landings = [r["landing_error_m"] for r in rows if r["landing_error_m"] is not None]
    return PresetSummary(
        preset=preset,
        missions=len(rows),
        successes=len(wins),
        interval=wilson_interval(len(wins), len(rows)),
        time_median_s=_stat(times, 50),
        time_p90_s=_stat(times, 90),
        path_error_mean_m=float(np.mean(means)) if means else None,
        path_error_max_m=max(maxes) if maxes else None,
        landing_error_median_m=_stat(landings, 50),
        failures=dict(sorted(Counter(r["failure_kind"] for r in rows if not r["success"]).items())),
    )


def _stat(values: list[float], percentile: float) -> float | None:
    return float(np.percentile(values, percentile)) if values else None


_HEADER = ("preset", "success", "95 % interval", "T_s med [s]", "T_s p90 [s]",
           "path mean [cm]", "path max [cm]", "landing med [cm]", "failures")


def format_tables(tables: dict[str, list[PresetSummary]], headings: dict[str, str]) -> str:
    """Plain-text tables, one per condition, each under its line of ``headings``."""
    out = []
    for cond, lines in tables.items():
        cells = [_HEADER] + [_cells(s) for s in lines]
        widths = [max(len(row[i]) for row in cells) for i in range(len(_HEADER))]
        out.append(headings.get(cond, f"condition {cond}"))
        for row in cells:
            out.append("  ".join(c.ljust(w) if i in (0, 8) else c.rjust(w)
                                 for i, (c, w) in enumerate(zip(row, widths, strict=True)))
                       .rstrip())
        out.append("")
    return "\n".join(out).rstrip("\n")


def _cells(s: PresetSummary) -> tuple[str, ...]:
    lo, hi = s.interval
    failures = ", ".join(f"{k} {n}" for k, n in s.failures.items()) or "-"
    return (s.preset, f"{s.successes}/{s.missions}", f"{lo:.2f}-{hi:.2f}",
            _f(s.time_median_s, 1), _f(s.time_p90_s, 1), _f(_cm(s.path_error_mean_m), 1),
            _f(_cm(s.path_error_max_m), 1), _f(_cm(s.landing_error_median_m), 1), failures)


def _cm(metres: float | None) -> float | None:
    return None if metres is None else 100 * metres


def _f(v: float | None, digits: int) -> str:
    return "-" if v is None else f"{v:.{digits}f}"
