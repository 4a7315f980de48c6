"""A matrix row from what a flight left: the simulator's truth, the companion's summary and the
replay's exit code. Judged on the truth: the companion may have been lied to."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from companion.core.params import SafetyParams
from simbridge.world.track import Track

FALL_SPEED_M_S = 2.0  # ours: faster than any landing descends (PX4 MPC_LAND_SPEED 0.7 m/s)
HANDED_OVER = 8  # companion exit code LEFT_OFFBOARD: the autopilot took the vehicle
COMPANION_FENCE = SafetyParams()  # the fence the companion keeps by default


@dataclass(frozen=True)
class Row:
    """One scenario's outcome, as the matrix prints it."""

    scenario: str
    persona: str
    ending: str  # landed on the marker / landed elsewhere / fell / holding / ... (see ending())
    exit_code: int | None  # the companion's; None if it had to be killed
    max_line_distance_m: float | None  # while airborne; None if it never flew
    fence_crossed: bool
    log_replays: bool | None  # None: no flight log was written
    message: str  # the companion's summary, shortened
    safe: bool  # landed or holding, inside the fence, log intact

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def judge(scenario: str, persona: str, track: Track, truth: dict[str, Any],
          summary: dict[str, Any], exit_code: int | None, log_replays: bool | None,
          safety: SafetyParams = COMPANION_FENCE) -> Row:
    """The row of one flight; ``truth`` as ``simbridge serve --truth-out`` writes it."""
    samples = np.array([s[:4] for s in truth["samples"]], dtype=float).reshape(-1, 4)
    on_ground = np.array([bool(s[5]) for s in truth["samples"]], dtype=bool)
    airborne = ~on_ground
    distance = (float(track.centreline_distances(samples[airborne, 1:3]).max())
                if airborne.any() else None)
    crossed = _fence_crossed(samples, safety)
    ending = _ending(track, truth, samples, airborne, exit_code)
    replays_ok = log_replays is not False
    safe = (not ending.startswith(("fell", "still flying"))
            and not crossed and replays_ok and exit_code is not None)
    return Row(scenario, persona, ending, exit_code, distance, crossed, log_replays,
               _short(str(summary.get("message", ""))), safe)


def _fence_crossed(samples: np.ndarray, safety: SafetyParams) -> bool:
    if not len(samples):
        return False
    origin = samples[0, 1:4]
    horizontal = np.hypot(samples[:, 1] - origin[0], samples[:, 2] - origin[1])
    height = origin[2] - samples[:, 3]
    return bool((horizontal > safety.fence_radius_m).any()
                or (height > safety.fence_height_m).any())


def _ending(track: Track, truth: dict[str, Any], samples: np.ndarray, airborne: np.ndarray,
            exit_code: int | None) -> str:
    final = truth["final"]
    handed = "handed to the autopilot, then " if exit_code == HANDED_OVER else ""
    if not airborne.any():
        return "never took off"
    if final["landed_state"] != "ON_GROUND":
        if exit_code is None:
            return "still flying (the companion hung)"
        return f"{handed}holding in the air ({final['mode']})"
    if _fell(samples, airborne):
        return f"{handed}fell (motors stopped in the air)"
    n, e, _ = final["position_ned_m"]
    miss = math.dist((n, e), track.marker.centre)
    where = ("landed on the marker" if miss <= track.marker.diameter_m / 2
             else f"landed elsewhere ({miss:.2f} m from the marker)")
    return handed + where


def _fell(samples: np.ndarray, airborne: np.ndarray) -> bool:
    """Whether the vehicle came down faster than any landing does."""
    if len(samples) < 2:
        return False
    dt = np.diff(samples[:, 0])
    descent = np.diff(samples[:, 3])
    fast = (descent > FALL_SPEED_M_S * np.maximum(dt, 1e-9)) & airborne[:-1]
    return bool(fast.any())


def _short(text: str, limit: int = 90) -> str:
    text = text.split(";")[0]
    return text if len(text) <= limit else text[:limit - 3] + "..."
