"""Position controllers of the simulated autopilot: target position and yaw in, rotor thrusts out.

Two presets, chosen by name with :func:`~simbridge.vehicle.controller_params.controller_preset`:

- ``"simulink"`` (:mod:`.minidrone`): the structure and gains of the MathWorks Parrot Minidrone
  controller the competition flew (docs/algorithm.md): position error -> roll/pitch reference
  (P 0.24 rad/m, D 0.1 rad/(m/s), in the yaw frame), attitude PID -> torques, altitude PID +
  gravity feed-forward -> thrust, total thrust <= 0.92 of the rotors' maximum. Its steady speed
  behind a carrot held ``lead`` metres ahead is about (P / D) * lead = 2.4 * lead: slow, like
  the paper's drone.
- ``"px4"`` (:mod:`.cascade`): PX4's multicopter cascade with its default gains (position P ->
  velocity PID -> acceleration -> thrust vector with tilt limit -> attitude P -> rate PID).

Both hold yaw at the target yaw, limit speed and tilt, and run every physics step. A target may
carry a velocity, a feed-forward (docs/algorithm.md, 'Velocity feed-forward'): the cascade adds
it to its position loop's velocity setpoint as PX4 does, the Minidrone loop damps the velocity
error instead of the velocity. Without one, both fly exactly as the position loop alone. All
state is scalar floats (see :mod:`simbridge.vehicle.quadrotor` for why). Each reads its per-step
constants from a slotted frozen dataclass (``gains``): as fast as unpacking them from a tuple
into locals, within 1 % either way. The Euler angles come from one
:func:`~simbridge.vehicle.rotation.attitude_terms` call, the cascade's six PID axes from two
:class:`~simbridge.vehicle.pid.PidAxes` calls; each such call costs about 2 % of an update,
which the rest of the update wins back: against the controllers before they were split
(``redline-bench-controller --baseline d099a8e``) the Minidrone update takes 0.97 of the time
(1.7 us) and the cascade update 0.99 (2.7 us).
"""

from __future__ import annotations

from typing import Protocol

from simbridge.vehicle.cascade import CascadeController
from simbridge.vehicle.controller_params import (
    CascadeParams,
    ControllerError,
    ControllerParams,
    MinidroneParams,
    controller_preset,
)
from simbridge.vehicle.minidrone import MinidroneController
from simbridge.vehicle.quadrotor import KinematicState, MamboParams
from simbridge.vehicle.rotation import AttitudeTerms


class PositionController(Protocol):
    """Target position (NED) and yaw -> four rotor thrust commands (N), one call per step."""

    @property
    def params(self) -> ControllerParams: ...

    def reset(self) -> None:
        """Forget integrators and derivative history (call while the vehicle sits on the floor)."""

    def update(
        self, dt_s: float, state: KinematicState, target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float, target_velocity_ned_m_s: tuple[float, float, float] | None = None,
        attitude: AttitudeTerms | None = None,
    ) -> tuple[float, float, float, float]:  # fmt: skip
        """Rotor thrust commands for the next ``dt_s`` (the velocity: a feed-forward, m/s).
        ``attitude``: ``attitude_terms`` of the state's quaternion and ``target_yaw_rad``, if
        the caller has worked them out already (the autopilot's telemetry does)."""


def create_controller(params: ControllerParams | str, vehicle: MamboParams) -> PositionController:
    """The controller for ``params`` (or a preset name)."""
    p = controller_preset(params) if isinstance(params, str) else params
    if isinstance(p, MinidroneParams):
        return MinidroneController(p, vehicle)
    if isinstance(p, CascadeParams):
        return CascadeController(p, vehicle)
    raise ControllerError(
        f"{type(p).__name__} names no controller structure: use MinidroneParams or CascadeParams"
    )
