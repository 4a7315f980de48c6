"""The vehicle's downward pinhole camera, rendered from a :class:`~simbridge.world.floor.FloorMap`.

Frames and conventions:

* Pose: ``position_ned_m`` is the vehicle's centre of mass in local NED, ``rotation_body_to_ned``
  the 3x3 matrix taking body FRD vectors to NED. The camera sits at ``offset_body_m`` (body FRD,
  default 0.1 m below the CoM) and moves and tilts with the body: roll and pitch move the image.
* Camera axes: the optical axis is body +z (down); image "up" (row 0 side) is body +x (forward);
  image right (larger column) is body +y (right). Level, yaw 0: a point north of the vehicle
  appears above the image centre, a point east of it right of the centre.
* Pixels: ``(col, row)`` with pixel centres at integers, (0, 0) the top-left pixel's centre. The
  principal point is the geometric image centre, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``
  (79.5, 59.5 for 160 x 120). The paper's IPS centre (row 60, col 80) is half a pixel right of
  and below it.
* Field of view: ``fov_rad`` spans the full image height (``fov_axis="vertical"``, default) or
  width (``"horizontal"``), edge to edge. VRML97 (ISO/IEC 14772-1:1997, 6.53 Viewpoint) defines
  fieldOfView as the minimum viewing angle, i.e. the smaller image dimension: the vertical one
  for the landscape 160 x 120 camera of the MathWorks world. Pixels are square (fx = fy).

Rendering: the floor plane maps to the image by a homography; ``cv2.warpPerspective`` samples the
floor raster (a mipmap level close to the pixel footprint, so the line's edges are anti-aliased),
optionally at ``supersample`` x the resolution followed by an INTER_AREA reduction. Rays that do
not reach the floor (at or above the horizon), floor beyond the raster and a camera at or below
the floor (a landed vehicle whose camera hangs under its CoM) all show the floor colour.
Blur, exposure gain and seeded noise follow, in that order, all off by default.

``rate_hz`` and ``latency_s`` are for the simulation loop that calls :meth:`Camera.render`
(capture every ``1 / rate_hz`` s, deliver ``latency_s`` later); ``render`` itself ignores them.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal, get_args

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from simbridge.world.floor import FloorMap

logger = logging.getLogger(__name__)

FovAxis = Literal["vertical", "horizontal"]

MAX_SIDE_PX = 4096
MIN_CAMERA_HEIGHT_M = 1e-4  # a camera at or below the floor sees nothing: floor colour frame
_HORIZON_EPS = 1e-9  # a ray's down component (per unit of optical-axis length) below this misses
_ROTATION_TOL = 1e-3  # allowed |R^T R - I| entries: catches garbage, tolerates float32 drift

# Camera frame (x right, y down in the image, z along the optical axis) in body FRD axes:
# x_cam = body +y, y_cam = body -x (image rows grow backwards), z_cam = body +z.
_R_CAM_TO_BODY = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
_EYE3 = np.eye(3)


class RenderError(ValueError):
    """The simulated camera cannot render: parameters out of range, or an impossible pose."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels: focal lengths and principal point (col, row)."""

    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraParams:
    """The downward camera of the Mambo as the competition world models it."""

    width_px: int = 160  # paper Table I: H x W = 120 x 160 px
    height_px: int = 120  # paper Table I
    fov_rad: float = math.radians(45.0)  # VRML97 Viewpoint fieldOfView default 0.785398 rad
    fov_axis: FovAxis = "vertical"  # VRML97: fieldOfView is the minimum angle (smaller side)
    offset_body_m: tuple[float, float, float] = (0.0, 0.0, 0.1)  # docs/algorithm.md: 0.1 m below
    rate_hz: float = 5.0  # paper: T_IPS = 0.2 s
    latency_s: float = 0.0  # ideal camera; no published figure for the Mambo's
    noise_std: float = 0.0  # Gaussian pixel noise, 8-bit units; off (the world renders clean)
    blur_px: float = 0.0  # Gaussian blur sigma in pixels; off
    exposure: float = 1.0  # brightness gain; 1 = as rendered
    seed: int = 0  # seeds the camera's own noise Generator
    supersample: int = 1  # >1: render larger, INTER_AREA down; 2 doubles render time

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if not _is_int(value) or not 2 <= value <= MAX_SIDE_PX:
                raise RenderError(f"{name} must be an integer in 2..{MAX_SIDE_PX}, got {value!r}")
        if not (math.isfinite(self.fov_rad) and 0.0 < self.fov_rad < math.pi):
            raise RenderError(
                f"fov_rad must be in (0, pi) radians, got {self.fov_rad!r} "
                f"(did you pass degrees? 45 deg = {math.radians(45.0):.6f} rad)"
            )
        if self.fov_axis not in get_args(FovAxis):
            raise RenderError(
                f"fov_axis must be one of {', '.join(get_args(FovAxis))}, got {self.fov_axis!r}"
            )
        if len(self.offset_body_m) != 3 or not all(math.isfinite(v) for v in self.offset_body_m):
            raise RenderError(
                f"offset_body_m must be three finite metres (body FRD), got {self.offset_body_m!r}"
            )
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise RenderError(f"rate_hz must be positive and finite, got {self.rate_hz!r}")
        checks = {"latency_s": self.latency_s, "noise_std": self.noise_std, "blur_px": self.blur_px}
        for name, value in checks.items():
            if not (math.isfinite(value) and value >= 0):
                raise RenderError(f"{name} must be >= 0 and finite, got {value!r}")
        if not (math.isfinite(self.exposure) and self.exposure > 0):
            raise RenderError(f"exposure gain must be positive and finite, got {self.exposure!r}")
        if not _is_int(self.seed):
            raise RenderError(f"seed must be an integer, got {self.seed!r}")
        if not _is_int(self.supersample) or not 1 <= self.supersample <= 4:
            raise RenderError(f"supersample must be an integer in 1..4, got {self.supersample!r}")

    @property
    def period_s(self) -> float:
        """Time between two captures."""
        return 1.0 / self.rate_hz

    def intrinsics(self) -> Intrinsics:
        """Focal lengths from the field of view; principal point at the image centre."""
        side = self.height_px if self.fov_axis == "vertical" else self.width_px
        focal = (side / 2.0) / math.tan(self.fov_rad / 2.0)
        return Intrinsics(focal, focal, (self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0)

    def metres_per_pixel(self, height_above_floor_m: float) -> float:
        """Floor size of one pixel at the centre of a level camera this high (camera, not CoM)."""
        if not (math.isfinite(height_above_floor_m) and height_above_floor_m > 0):
            raise RenderError(
                f"height_above_floor_m must be positive, got {height_above_floor_m!r}"
            )
        return height_above_floor_m / self.intrinsics().fx


class Camera:
    """Renders what the downward camera sees from a vehicle pose; one seeded noise Generator."""

    def __init__(self, params: CameraParams, floor_map: FloorMap) -> None:
        self.params = params
        self.floor_map = floor_map
        self.intrinsics = params.intrinsics()
        self._rng = np.random.default_rng(params.seed)
        self._offset = np.array(params.offset_body_m, dtype=np.float64)
        s = params.supersample
        self._size_s = (params.width_px * s, params.height_px * s)  # (cols, rows) rendered
        # Rendered pixel (u_s, v_s) -> image coordinates (centres of s x s blocks agree).
        a = (0.5 / s) - 0.5
        sample_to_image = np.array([[1.0 / s, 0.0, a], [0.0, 1.0 / s, a], [0.0, 0.0, 1.0]])
        self._sample_to_ray_cam = np.linalg.inv(self.intrinsics.matrix) @ sample_to_image
        ws, hs = self._size_s
        self._corners = np.array(
            [[0.0, 0.0, 1.0], [ws - 1.0, 0.0, 1.0], [0.0, hs - 1.0, 1.0], [ws - 1.0, hs - 1.0, 1.0]]
        )
        self._cols_s = np.arange(ws, dtype=np.float64)[None, :]
        self._rows_s = np.arange(hs, dtype=np.float64)[:, None]
        self._border = tuple(float(v) for v in floor_map.floor_rgb)
        self._ne_to_px = tuple(floor_map.ne_to_px(k) for k in range(len(floor_map.levels)))
        self._sample_fx = self.intrinsics.fx * s

    def reset(self, seed: int | None = None) -> None:
        """Restart the noise sequence, from ``seed`` or from ``params.seed``."""
        self._rng = np.random.default_rng(self.params.seed if seed is None else seed)

    def metres_per_pixel(self, height_above_floor_m: float) -> float:
        """See :meth:`CameraParams.metres_per_pixel`."""
        return self.params.metres_per_pixel(height_above_floor_m)

    def camera_pose(
        self, position_ned_m: ArrayLike, rotation_body_to_ned: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Camera position (NED, m) and the camera-to-NED rotation for a vehicle pose."""
        p, r = _check_pose(position_ned_m, rotation_body_to_ned)
        return p + r @ self._offset, r @ _R_CAM_TO_BODY

    def project(
        self, point_ned_m: ArrayLike, position_ned_m: ArrayLike, rotation_body_to_ned: ArrayLike
    ) -> tuple[float, float] | None:
        """Image ``(col, row)`` of a NED point, or None when it is behind the camera."""
        cam, r_cam_to_ned = self.camera_pose(position_ned_m, rotation_body_to_ned)
        point = np.asarray(point_ned_m, dtype=np.float64).reshape(3)
        x, y, z = (r_cam_to_ned.T @ (point - cam)).tolist()
        if z <= 0:
            return None
        k = self.intrinsics
        return k.cx + k.fx * x / z, k.cy + k.fy * y / z

    def render(
        self, position_ned_m: ArrayLike, rotation_body_to_ned: ArrayLike
    ) -> NDArray[np.uint8]:
        """The (H, W, 3) uint8 RGB frame seen from the vehicle pose (NED position, body->NED)."""
        cam, r_cam_to_ned = self.camera_pose(position_ned_m, rotation_body_to_ned)
        height_m = -float(cam[2])
        sample_to_ray = r_cam_to_ned @ self._sample_to_ray_cam  # rendered pixel -> NED ray
        # Down components of the corner pixels' rays; linear in (col, row), so extreme at corners.
        w_corners = (self._corners @ sample_to_ray[2]).tolist()
        if height_m <= MIN_CAMERA_HEIGHT_M or max(w_corners) <= _HORIZON_EPS:
            logger.debug("camera at %.3f m sees no floor; floor-colour frame", height_m)
            frame = np.empty((self.params.height_px, self.params.width_px, 3), dtype=np.uint8)
            frame[:] = self.floor_map.floor_rgb
            return self._effects(frame)
        frame = self._warp(cam, height_m, r_cam_to_ned, sample_to_ray)
        if min(w_corners) <= _HORIZON_EPS:  # part of the view is sky: paint it floor
            down = sample_to_ray[2]
            w = down[0] * self._cols_s + down[1] * self._rows_s + down[2]
            frame[w <= _HORIZON_EPS] = self.floor_map.floor_rgb
        if self.params.supersample > 1:
            small = np.empty((self.params.height_px, self.params.width_px, 3), dtype=np.uint8)
            cv2.resize(frame, small.shape[1::-1], dst=small, interpolation=cv2.INTER_AREA)
            frame = small
        return self._effects(frame)

    def _warp(
        self,
        cam: NDArray[np.float64],
        height_m: float,
        r_cam_to_ned: NDArray[np.float64],
        sample_to_ray: NDArray[np.float64],
    ) -> NDArray[np.uint8]:
        # A ray d from the camera meets the floor at cam + (h / d_down) d, i.e. homogeneous
        # (north, east, 1) ~ [[h, 0, cam_n], [0, h, cam_e], [0, 0, 1]] @ d.
        ray_to_floor = np.array([[height_m, 0.0, cam[0]], [0.0, height_m, cam[1]], [0.0, 0.0, 1.0]])
        # Mipmap level: the pixel footprint along the optical axis vs the raster's resolution.
        axis_down = float(r_cam_to_ned[2, 2])
        range_m = height_m / axis_down if axis_down > 0.1 else 10.0 * height_m
        ratio = range_m / self._sample_fx / self.floor_map.resolution_m_per_px(0)
        level = min(max(int(math.log2(ratio)), 0), len(self._ne_to_px) - 1)
        sample_to_raster = self._ne_to_px[level] @ ray_to_floor @ sample_to_ray
        ws, hs = self._size_s
        frame = np.empty((hs, ws, 3), dtype=np.uint8)
        cv2.warpPerspective(
            self.floor_map.levels[level],
            sample_to_raster,
            self._size_s,
            dst=frame,
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=self._border,
        )
        return frame

    def _effects(self, frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
        p = self.params
        if p.blur_px > 0:
            blurred = np.empty_like(frame)
            cv2.GaussianBlur(frame, (0, 0), sigmaX=p.blur_px, dst=blurred)
            frame = blurred
        if p.exposure == 1.0 and p.noise_std == 0.0:
            return frame
        f = frame.astype(np.float32)
        if p.exposure != 1.0:
            f *= np.float32(p.exposure)
        if p.noise_std > 0:
            f += self._rng.standard_normal(f.shape, dtype=np.float32) * np.float32(p.noise_std)
        np.rint(f, out=f)
        np.clip(f, 0.0, 255.0, out=f)
        return f.astype(np.uint8)


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _check_pose(
    position_ned_m: ArrayLike, rotation_body_to_ned: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    p = np.asarray(position_ned_m, dtype=np.float64)
    r = np.asarray(rotation_body_to_ned, dtype=np.float64)
    if p.shape != (3,) or r.shape != (3, 3):
        raise RenderError(
            f"pose must be a (3,) NED position and a (3, 3) body-to-NED rotation, "
            f"got shapes {p.shape} and {r.shape}"
        )
    # One comparison catches both: NaN fails it, and so does a non-orthonormal matrix.
    if not float(np.abs(r.T @ r - _EYE3).max()) <= _ROTATION_TOL or not math.isfinite(p.sum()):
        if not (np.isfinite(p).all() and np.isfinite(r).all()):
            raise RenderError("pose contains NaN or infinity")
        raise RenderError("rotation_body_to_ned is not orthonormal (is the quaternion normalised?)")
    return p, r
