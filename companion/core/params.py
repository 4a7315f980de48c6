"""Parameters of the image processing system, the path planner and the mission, with presets.

Every default cites its source: "paper" is Table I of Terlizzi et al., ICUAS 2021; "model" is
the authors' published Simulink model (its parameter files). Presets are chosen by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any


class ParamError(ValueError):
    """A parameter value is out of range or unknown."""


def _check(cond: bool, what: str) -> None:
    if not cond:
        raise ParamError(what)


@dataclass(frozen=True)
class IpsParams:
    """Image processing system (paper Algorithm 2)."""

    green_divisor: float = 2.0  # G_G, paper Table I
    blue_divisor: float = 2.0  # G_B, paper Table I
    threshold: int = 150  # K_T on R - G/G_G - B/G_B, paper Table I (model: 100)
    erosion_px: int = 8  # square erosion kernel; paper: the step, no size given (model: 8)
    r_min_px: float = 26.0  # annulus inner radius at 160x120, paper Table I (model: 27)
    r_max_px: float = 28.0  # annulus outer radius at 160x120, paper Table I
    sector_rad: float = 2.3  # Theta, total width of the search sector, paper Table I
    initial_bearing_rad: float | None = None  # None: first frame searches the whole annulus
    marker_erosion_radius_px: int = 11  # disc that removes the 10 cm line, keeps the disc (model)
    reference_width_px: int = 160  # radii above are for this width; scaled for other sizes
    red_dominant: bool = False  # also require R >= G + B, a chromaticity test (Redline's)

    def __post_init__(self) -> None:
        _check(self.green_divisor > 0 and self.blue_divisor > 0, "colour divisors must be > 0")
        _check(0 <= self.threshold <= 255, f"threshold {self.threshold} must be in 0..255")
        _check(not self.red_dominant or self.green_divisor == self.blue_divisor == 2,
               "red_dominant needs the paper's green_divisor = blue_divisor = 2")
        _check(self.erosion_px >= 0, "erosion_px must be >= 0")
        _check(0 < self.r_min_px < self.r_max_px, "need 0 < r_min_px < r_max_px")
        _check(0 < self.sector_rad <= 2 * math.pi, "sector_rad must be in (0, 2*pi]")
        _check(self.marker_erosion_radius_px >= 1, "marker_erosion_radius_px must be >= 1")
        _check(self.reference_width_px > 0, "reference_width_px must be > 0")


@dataclass(frozen=True)
class PlannerParams:
    """Path planner (paper Algorithm 1), run every ``period_s``."""

    period_s: float = 5e-3  # T_PP, paper Table I
    alpha_m_per_px: float = 0.0038  # lead per pixel of VTP error while following (model)
    beta_m_per_px: float = 0.0022  # lead per pixel of marker error (model; paper 18e-3, see README)
    height_m: float = 1.1  # z_H of the body; camera 0.1 m lower sees the floor at 1 m (model)
    centred_px: float = 2.5  # marker counted as centred within this error (model)
    kick_threshold_px: float = 0.0  # derivative kick when |delta e| >= this; 0 = off (model: 2)
    kick_gain_m_per_px: float = 0.0  # kick lead per pixel of error jump (model: 0.002)
    kick_duration_s: float = 0.2  # how long a kick lasts (model)

    def __post_init__(self) -> None:
        _check(self.period_s > 0, "period_s must be > 0")
        _check(0 < self.alpha_m_per_px <= 0.05, f"alpha {self.alpha_m_per_px} not in (0, 0.05]")
        _check(0 < self.beta_m_per_px <= 0.05, f"beta {self.beta_m_per_px} m/px not in (0, 0.05]")
        _check(0.3 <= self.height_m <= 10, f"height_m {self.height_m} not in 0.3..10")
        _check(self.centred_px > 0, "centred_px must be > 0")
        _check(self.kick_threshold_px >= 0 and self.kick_gain_m_per_px >= 0, "kick must be >= 0")
        _check(self.kick_duration_s >= 0, "kick_duration_s must be >= 0")


@dataclass(frozen=True)
class MissionParams:
    """State machine (paper Fig. 4) and the safe behaviour around it."""

    hover_band_m: tuple[float, float] = (1.0, 1.2)  # take-off done inside this height (model)
    lost_hold_s: float = 3.0  # line lost, no marker: hold this long, then land (ours)
    recovered_s: float = 1.0  # a loss is over once the line is followed this long again (ours)
    frame_timeout_s: float = 1.0  # no new frame for this long: hold, then land (ours)
    landed_height_m: float = 0.05  # below this with landed telemetry the mission is over (ours)
    centring_timeout_s: float = 15.0  # not centred over the marker this long: land (ours;
    # centring takes 2 to 3 s on the default track, longer only when the control loop is late)
    # The same frame while the vehicle moved farther than this: the camera froze (ours: 7 px
    # of floor at 1 m, under one 5 Hz frame at the mission's 0.25 m/s; estimate noise is mm).
    frozen_motion_m: float = 0.05
    # Hovering after take-off with frames but no line in the annulus this long: land (ours;
    # the line is found in the first frame at the hover height on every track that can be flown)
    line_search_s: float = 20.0

    def __post_init__(self) -> None:
        lo, hi = self.hover_band_m
        _check(0 < lo < hi, "hover_band_m must be (low, high) with 0 < low < high")
        _check(self.lost_hold_s >= 0, "lost_hold_s must be >= 0")
        _check(self.recovered_s >= 0, "recovered_s must be >= 0")
        _check(self.frame_timeout_s > 0, "frame_timeout_s must be > 0")
        _check(self.frozen_motion_m > 0, "frozen_motion_m must be > 0")
        _check(self.landed_height_m > 0, "landed_height_m must be > 0")
        _check(self.centring_timeout_s > 0, "centring_timeout_s must be > 0")
        _check(self.line_search_s > 0, "line_search_s must be > 0")


@dataclass(frozen=True)
class CameraGeometry:
    """What the tracker must know of the camera to turn pixels into floor metres."""

    fov_rad: float = math.radians(45.0)  # competition world: VRML default field of view
    fov_axis: str = "vertical"  # VRML97: fieldOfView spans the smaller image side
    below_body_m: float = 0.1  # camera 0.1 m below the centre of mass (competition model)

    def __post_init__(self) -> None:
        _check(0 < self.fov_rad < math.pi, "fov_rad must be in (0, pi)")
        _check(self.fov_axis in ("vertical", "horizontal"), "fov_axis: vertical or horizontal")
        _check(0 <= self.below_body_m < 1, "below_body_m must be in [0, 1)")

    def focal_px(self, width_px: int, height_px: int) -> float:
        """Focal length in pixels of a pinhole camera with this field of view."""
        side = height_px if self.fov_axis == "vertical" else width_px
        return side / 2 / math.tan(self.fov_rad / 2)


@dataclass(frozen=True)
class TrackingParams:
    """Redline's tracker (companion/core/tracking.py): remembers the flown path (all ours)."""

    sector_rad: float = math.radians(240)  # wide search: the flown strip is excluded instead
    flown_width_m: float = 0.07  # line pixels this close to the flown path are behind us
    path_spacing_m: float = 0.01  # flown path sampled every centimetre
    path_points: int = 2000  # about 20 m of flown path remembered
    marker_erosion_px: int = 6  # disc radius at 160 px width, on the eroded mask
    marker_min_px: int = 20  # smallest surviving blob taken for the marker
    land_speed_max_m_s: float = 0.05  # centred and slower than this: land
    marker_damping_s: float = 0.45  # END_MARKER: the marker less this x velocity (0.3: slower)
    marker_integral_per_s: float = 0.5  # ... plus this x the integral of the remaining error
    marker_integral_max_m: float = 0.05  # ... up to this far (ArduPilot stops ~2 cm short)
    # END_MARKER descends as it centres: to this body height, no lower than it + the slope x the
    # distance to the marker (which stays in view; ours: the landing starts lower). Centred is
    # judged in metres: the planner's centred_px at its height_m, whatever the height.
    marker_height_m: float = 0.45
    marker_descent_slope: float = 2.0
    marker_diameter_m: float = 0.20  # the end marker's disc (docs/algorithm.md, "The scene")
    # A marker's survivor is round: principal axes within this ratio (ours: the disc's measures
    # 1.05-1.14 at 0.7-1 m, the hairpin's apex wedge 6.6; docs/algorithm.md, "The marker's shape")
    marker_elongation_max: float = 1.6
    # ... and its diameter within these multiples of the expected one (ours: 0.82-0.91 measured)
    marker_size_ratio: tuple[float, float] = (0.5, 1.4)
    marker_gate_m: float = 0.30  # the marker lies this close to where the line was last seen
    beyond_step_px: int = 2  # no line in the annulus: look at every 2nd row and column ...
    beyond_min_px: int = 8  # ... and fly toward the nearest line if this many are off the path
    # Line lost with no marker in view: climb to this body height over where it was lost (the
    # camera's footprint grows with the height: 1.6 m of floor east-west at 1.6 m above it, where
    # the 10 cm line is still 4 px wide after the IPS' 8 px erosion) for at most search_hold_s,
    # then land (ours; the fence is 3 m)
    search_height_m: float = 1.7
    search_hold_s: float = 6.0
    arc_gap_rad: float = 0.15  # annulus candidates this far apart in bearing are two arcs (ours:
    # 4 px of the 27 px ring; a line's arc has no gap)

    def __post_init__(self) -> None:
        _check(0 < self.sector_rad <= 2 * math.pi, "sector_rad must be in (0, 2*pi]")
        _check(self.flown_width_m > 0, "flown_width_m must be > 0")
        _check(self.path_spacing_m > 0 and self.path_points > 0, "path sampling must be > 0")
        _check(self.marker_erosion_px >= 1 and self.marker_min_px >= 1, "marker sizes >= 1")
        _check(self.marker_diameter_m > 0, "marker_diameter_m must be > 0")
        _check(self.marker_elongation_max >= 1, "marker_elongation_max must be >= 1")
        low, high = self.marker_size_ratio
        _check(0 < low < high, "marker_size_ratio must be (low, high) with 0 < low < high")
        _check(self.marker_gate_m > 0, "marker_gate_m must be > 0")
        _check(self.beyond_step_px >= 1 and self.beyond_min_px >= 1, "beyond_* must be >= 1")
        _check(0.3 <= self.search_height_m <= 10, "search_height_m must be in 0.3..10")
        _check(self.search_hold_s >= 0, "search_hold_s must be >= 0")
        _check(0 < self.arc_gap_rad < math.pi, "arc_gap_rad must be in (0, pi)")
        _check(self.land_speed_max_m_s > 0, "land_speed_max_m_s must be > 0")
        _check(0 <= self.marker_damping_s <= 2, "marker_damping_s must be in 0..2")
        _check(0 <= self.marker_integral_per_s <= 5, "marker_integral_per_s must be in 0..5")
        _check(0 <= self.marker_integral_max_m <= 0.5, "marker_integral_max_m must be in 0..0.5")
        _check(0.3 <= self.marker_height_m <= 10, "marker_height_m must be in 0.3..10")
        _check(self.marker_descent_slope >= 0, "marker_descent_slope must be >= 0")


@dataclass(frozen=True)
class TrajectoryParams:
    """Redline's trajectory: a map of the line, a speed profile, a carrot (companion/core/
    line_map.py, speed_profile.py, carrot.py; docs/algorithm.md, 'Redline's trajectory'; ours).
    Off: the paper's pixel lead. Pixel sizes hold at 160 px width and scale with it."""

    enabled: bool = False
    step_px: float = 8.0  # the chain's ring radius: 5.5 cm of floor at 1 m
    half_angle_rad: float = math.radians(60)  # the chain turns at most this much per step
    min_ring_px: int = 3  # fewer line pixels on the ring: the line ends there
    back_steps: int = 3  # steps from the VTP back towards the vehicle (the VTP is 27 px out)
    ahead_steps: int = 12  # steps on from the VTP (the image edge stops the chain first)
    reuse_heading_m: float = 0.1  # the chain starts along the last map where it is this near
    speed_max_m_s: float = 0.7  # on a straight (ours; 0.8 lost missions, docs/algorithm.md)
    corner_speed_m_s: float = 0.2  # at a corner of corner_full_rad or sharper
    corner_full_rad: float = math.radians(60)  # the corner cap falls linearly up to this turn
    corner_window_m: float = 0.08  # a vertex's turn: heading change over this either side
    # braking the rule assumes: the competition's loop with velocity_damping_s has a velocity
    # time constant of 1 / (5 g D) = 0.2 s and a 20 degree tilt (3.6 m/s^2); 0.6 keeps a
    # margin (ours; 0.7 overshot a corner of random track 7 onto a distractor's loose line)
    brake_m_s2: float = 0.6
    lead_max_m: float = 0.2  # the carrot at most this far along the line ahead of the vehicle
    lag_max_m: float = 0.1  # ... and at most this far behind it
    # The setpoint leads the carrot by this x its velocity: what a position-only autopilot lags
    # at a steady speed (the competition's loop: D/P = 0.1 / 0.24 = 0.42 s). An autopilot
    # that flies the feed-forward velocity itself (PX4, ArduPilot, simbridge's controllers)
    # lags far less: 0.1 (ours, docs/algorithm.md: 0.42 with PX4's cascade overshoots the
    # default track's corners, 0 loses hairpin_170's apex with the competition's loop)
    autopilot_lag_s: float = 0.1
    # ... and this x (carrot's velocity - vehicle's): with the competition's loop, velocity
    # feedback D (1 + this / autopilot_lag_s) = 5 D, which damps its ringing (ours)
    velocity_damping_s: float = 1.68
    cross_gain: float = 2.0  # the carrot's offset across the line counts 1 + this (ours)
    speed_lead_s: float = 0.2  # the speed flown: the profile's where the vehicle is this later
    stall_m: float = 0.02  # the vehicle this near the map's end: the paper's lead at the VTP
    marker_end_m: float = 0.15  # a map ending within this beyond the marker ends at its centre

    def __post_init__(self) -> None:
        _check(self.step_px >= 2, "step_px must be >= 2")
        _check(0 < self.half_angle_rad <= math.pi / 2, "half_angle_rad must be in (0, pi/2]")
        _check(self.min_ring_px >= 1, "min_ring_px must be >= 1")
        _check(self.back_steps >= 0 and self.ahead_steps >= 1, "chain steps: back >= 0, ahead >= 1")
        _check(0 < self.corner_speed_m_s <= self.speed_max_m_s <= 5,
               "need 0 < corner_speed_m_s <= speed_max_m_s <= 5")
        _check(0 < self.corner_full_rad <= math.pi, "corner_full_rad must be in (0, pi]")
        _check(self.reuse_heading_m >= 0, "reuse_heading_m must be >= 0")
        _check(self.corner_window_m > 0, "corner_window_m must be > 0")
        _check(self.brake_m_s2 > 0, "brake_m_s2 must be > 0")
        _check(0 < self.lead_max_m <= 1 and 0 <= self.lag_max_m <= 1,
               "lead_max_m must be in (0, 1], lag_max_m in [0, 1]")
        _check(0 <= self.autopilot_lag_s <= 2, "autopilot_lag_s must be in 0..2")
        _check(0 <= self.velocity_damping_s <= 5, "velocity_damping_s must be in 0..5")
        _check(0 <= self.cross_gain <= 5, "cross_gain must be in 0..5")
        _check(0 <= self.speed_lead_s <= 1, "speed_lead_s must be in 0..1")
        _check(self.marker_end_m >= 0 and self.stall_m >= 0, "marker_end_m, stall_m >= 0")


@dataclass(frozen=True)
class SafetyParams:
    """The safety envelope (companion/core/envelope.py): the fence and the telemetry gate (ours)."""

    fence_radius_m: float = 10.0  # setpoints within this of the take-off point (arena: 4 x 4 m)
    fence_height_m: float = 3.0  # ... and at most this far above it (the mission flies 1.1 m)
    max_speed_m_s: float = 10.0  # faster telemetry is refused (PX4's MPC_XY_VEL_MAX is 12 m/s)
    jump_margin_m: float = 0.5  # a position step beyond max_speed x dt plus this is refused
    max_position_m: float = 1e4  # a position farther than this from the local origin is refused

    def __post_init__(self) -> None:
        _check(0 < self.fence_radius_m <= 1e3, "fence_radius_m must be in (0, 1000]")
        _check(0 < self.fence_height_m <= 100, "fence_height_m must be in (0, 100]")
        _check(0 < self.max_speed_m_s <= 100, "max_speed_m_s must be in (0, 100]")
        _check(0 <= self.jump_margin_m <= 100, "jump_margin_m must be in 0..100")
        _check(0 < self.max_position_m <= 1e6, "max_position_m must be in (0, 1e6]")


@dataclass(frozen=True)
class HoughParams:
    """The peer baseline (companion/core/hough.py): a common open-source line follower's design,
    docs/design.md, 'The hough baseline'. Pixel sizes hold at 160 px width and scale with it."""

    hue_tolerance: int = 10  # red: OpenCV hue (0..179) within this of 0 (common HSV recipe)
    saturation_min: int = 100  # HSV saturation floor, 0..255 (common HSV recipe)
    value_min: int = 60  # HSV value floor, 0..255 (common HSV recipe; the dim room's red is 102)
    open_px: int = 3  # square opening that removes speckle before the contours (common recipe)
    line_min_px: int = 40  # smallest contour taken for the line, pixels (ours: noise blobs)
    pad_min_px: int = 300  # smallest round blob taken for the landing pad (a 20 cm disc: 660)
    # round: the blob fills at least this of its smallest enclosing circle (a disc 1, a square
    # 2/pi = 0.64); not 4 pi area / perimeter^2, which a JPEG's 2 x 2 colour blocks spoil (ours)
    pad_fill: float = 0.75
    lead_m: float = 0.10  # setpoint this far ahead along the line: about 0.25 m/s (README)
    lateral_gain: float = 1.0  # metres of correction per metre of offset (1: onto the line)
    heading_gain: float = 1.0  # yaw setpoint = yaw + this x heading error (0: hold the heading)
    end_ahead_m: float = 0.10  # the line has ended when its far end is nearer ahead than this
    approach_gain: float = 0.3  # at the end: setpoint = position + this x offset to the target
    # region of interest, floor metres: the line is fitted to its pixels within this of its
    # pixel nearest the vehicle (the usual follower's crop; the size ours: 2.5 line widths, well
    # inside the view's 0.41 m half height)
    roi_m: float = 0.25
    # slowing at a corner: the lead is lead_m x cos(the turn still to make), down to this
    # fraction of it (the usual follower's lower speed in a curve; the floor ours)
    corner_lead_min: float = 0.3

    def __post_init__(self) -> None:
        _check(0 <= self.hue_tolerance <= 90, "hue_tolerance must be in 0..90")
        _check(0 <= self.saturation_min <= 255 and 0 <= self.value_min <= 255,
               "saturation_min and value_min must be in 0..255")
        _check(self.open_px >= 0, "open_px must be >= 0")
        _check(self.line_min_px >= 1 and self.pad_min_px >= 1, "blob sizes must be >= 1")
        _check(0 < self.pad_fill <= 1, "pad_fill must be in (0, 1]")
        _check(0 < self.lead_m <= 1, f"lead_m {self.lead_m} not in (0, 1]")
        _check(0 <= self.lateral_gain <= 2, "lateral_gain must be in 0..2")
        _check(0 <= self.heading_gain <= 1, "heading_gain must be in 0..1")
        _check(0 <= self.end_ahead_m <= 1, "end_ahead_m must be in 0..1")
        _check(0 < self.approach_gain <= 1, "approach_gain must be in (0, 1]")
        _check(0 < self.roi_m <= 5, f"roi_m {self.roi_m} not in (0, 5]")
        _check(0 <= self.corner_lead_min <= 1, "corner_lead_min must be in 0..1")


ALGORITHMS = ("paper", "redline", "hough")


@dataclass(frozen=True)
class PilotParams:
    """Everything the companion core needs: IPS, planner and mission."""

    algorithm: str = "paper"  # "paper": Algorithm 2 as published; "redline": with the tracker;
    # "hough": the peer baseline, a common open-source follower (docs/design.md)
    ips: IpsParams = field(default_factory=IpsParams)
    planner: PlannerParams = field(default_factory=PlannerParams)
    mission: MissionParams = field(default_factory=MissionParams)
    tracking: TrackingParams = field(default_factory=TrackingParams)
    camera: CameraGeometry = field(default_factory=CameraGeometry)
    safety: SafetyParams = field(default_factory=SafetyParams)
    hough: HoughParams = field(default_factory=HoughParams)
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)  # redline only

    def __post_init__(self) -> None:
        _check(self.algorithm in ALGORITHMS, f"algorithm {self.algorithm!r}: one of {ALGORITHMS}")
        _check(not self.trajectory.enabled or self.algorithm == "redline",
               "trajectory.enabled needs algorithm 'redline' (the tracker maps the line)")
        _check(self.planner.height_m < self.safety.fence_height_m,
               f"planner.height_m {self.planner.height_m} must be below the fence's "
               f"safety.fence_height_m {self.safety.fence_height_m}")


# The paper's alpha (Table I / Fig. 8, "m/px") and this simulator's metres of lead per pixel are
# not the same unit. The authors' model flies the paper's fastest run (alpha = 0.05) with
# 0.0038 m/px, so a paper alpha maps to PAPER_ALPHA_SCALE * alpha metres per pixel. See README.
PAPER_ALPHA_SCALE = 0.0038 / 0.05


def paper_alpha(alpha: float) -> float:
    """Metres of lead per pixel that correspond to the paper's ``alpha``."""
    _check(0 < alpha <= 0.5, f"paper alpha {alpha} not in (0, 0.5]")
    return alpha * PAPER_ALPHA_SCALE


PRESETS: dict[str, PilotParams] = {
    # Table I of the paper; alpha 0.05 (its fastest run), beta 18e-3 mapped like alpha.
    "paper": PilotParams(
        ips=IpsParams(),
        planner=PlannerParams(
            alpha_m_per_px=paper_alpha(0.05), beta_m_per_px=paper_alpha(18e-3)
        ),
    ),
    # The paper's algorithm and numbers, with Redline's tracker (hairpins, busy views) and a
    # line test that holds in any light: red dominant, K_T 30 (docs/algorithm.md, "Red at any
    # light").
    "redline": PilotParams(
        algorithm="redline",
        ips=IpsParams(threshold=30, red_dominant=True),
        planner=PlannerParams(  # at the setpoint stream's 50 Hz (docs/algorithm.md)
            period_s=0.02, alpha_m_per_px=paper_alpha(0.05), beta_m_per_px=paper_alpha(18e-3)
        ),
        trajectory=TrajectoryParams(enabled=True),
    ),
    # The authors' Simulink model: K_T 100, 8x8 erosion, annulus 27..28, sector +-pi/2.9,
    # alpha 0.0038, beta 0.0022, derivative kick.
    "authors": PilotParams(
        ips=IpsParams(threshold=100, erosion_px=8, r_min_px=27.0, sector_rad=2 * math.pi / 2.9),
        planner=PlannerParams(
            alpha_m_per_px=0.0038,
            beta_m_per_px=0.0022,
            kick_threshold_px=2.0,
            kick_gain_m_per_px=0.002,
        ),
    ),
    # The peer baseline: HSV threshold, the contour under the vehicle fitted (cv2.fitLine) near
    # it, P-law, yaw to the line, slower while turning (docs/design.md, "The hough baseline").
    "hough": PilotParams(algorithm="hough"),
}


DEFAULT_PRESET = "redline"


def preset(name: str) -> PilotParams:
    """The preset called ``name``; raises :class:`ParamError` naming the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ParamError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}") from None


def preset_params(name: str, alpha: float | None = None) -> PilotParams:
    """The preset ``name``, flying the paper's ``alpha`` (see :func:`paper_alpha`) if given."""
    params = preset(name)
    if alpha is None:
        return params
    return replace(params, planner=override(params.planner, alpha_m_per_px=paper_alpha(alpha)))


def override(params: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` that names the valid fields when given a wrong one."""
    valid = {f.name for f in fields(params)}
    wrong = sorted(set(changes) - valid)
    if wrong:
        raise ParamError(f"unknown parameter(s) {wrong}; valid: {sorted(valid)}")
    return replace(params, **changes)
