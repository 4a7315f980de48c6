"""Draw what the IPS saw on a copy of its frame: path mask, annulus, sector, VTP, marker."""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.core.ips import FrameError, IpsResult

_SHIFT = 4  # sub-pixel bits for cv2 drawing: the annulus centre may sit between pixels
_ONE = 1 << _SHIFT
# RGB colours
PATH_RGB = (255, 255, 255)
ANNULUS_RGB = (255, 220, 0)
SECTOR_RGB = (0, 200, 255)
VTP_RGB = (0, 255, 0)
MARKER_RGB = (255, 0, 255)


def draw_overlay(
    frame: NDArray[np.uint8], result: IpsResult, scale: int = 1
) -> NDArray[np.uint8]:
    """A new RGB image: ``frame`` with ``result`` drawn on it (``frame`` is left untouched).

    ``scale`` > 1 enlarges the frame (nearest neighbour) first, so the drawing stays legible
    on a 160x120 frame; pixel centres map to pixel centres.
    """
    if scale < 1:
        raise ValueError(f"scale must be >= 1, got {scale}")

    def _pt(row: float, col: float) -> tuple[int, int]:
        """(row, col) of the frame to a cv2 point (x, y) with _SHIFT fractional bits."""
        return (round((col * scale + (scale - 1) / 2) * _ONE),
                round((row * scale + (scale - 1) / 2) * _ONE))

    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise FrameError(f"overlay needs an (H, W, 3) uint8 RGB frame, got {frame.shape}")
    if frame.shape[:2] != result.mask.shape:
        raise FrameError(
            f"frame is {frame.shape[1]}x{frame.shape[0]} px but the result is for "
            f"{result.mask.shape[1]}x{result.mask.shape[0]}"
        )
    out: NDArray[np.uint8] = frame.copy()
    path = result.mask > 0
    out[path] = (out[path] // 2 + np.array(PATH_RGB, np.uint8) // 2).astype(np.uint8)
    if scale > 1:
        h, w = out.shape[:2]
        out = np.asarray(cv2.resize(out, (w * scale, h * scale),
                                    interpolation=cv2.INTER_NEAREST), dtype=np.uint8)
    rc, cc = result.centre_rc
    r_min, r_max = result.annulus_px
    centre = _pt(rc, cc)
    for radius in (r_min, r_max):
        cv2.circle(out, centre, round(radius * scale * _ONE), ANNULUS_RGB, 1, cv2.LINE_AA,
                   _SHIFT)
    sector_centre, width = result.sector
    if sector_centre is not None and width < 2 * math.pi:
        for edge in (sector_centre - width / 2, sector_centre + width / 2):
            # bearing: 0 = image up, +pi/2 = image right
            tip = _pt(rc - r_max * math.cos(edge), cc + r_max * math.sin(edge))
            cv2.line(out, centre, tip, SECTOR_RGB, 1, cv2.LINE_AA, _SHIFT)
    if result.vtp_rc is not None:
        cv2.circle(out, _pt(*result.vtp_rc), 3 * scale * _ONE, VTP_RGB, -1, cv2.LINE_AA, _SHIFT)
    if result.marker_rc is not None:
        x, y = _pt(*result.marker_rc)
        arm = 5 * scale * _ONE
        cv2.line(out, (x - arm, y), (x + arm, y), MARKER_RGB, 2, cv2.LINE_AA, _SHIFT)
        cv2.line(out, (x, y - arm), (x, y + arm), MARKER_RGB, 2, cv2.LINE_AA, _SHIFT)
    return out


def camera_and_mask(frame: NDArray[np.uint8], result: IpsResult, scale: int = 1,
                    gap_px: int = 4) -> NDArray[np.uint8]:
    """One RGB panel: the frame with the overlay (left) and the IPS's mask with the same
    drawing (right), ``gap_px`` of dark grey between; what the video and the live view show."""
    cam = draw_overlay(frame, result, scale)
    mask = draw_overlay(np.zeros_like(frame), result, scale)
    gap = np.full((cam.shape[0], gap_px, 3), 40, np.uint8)
    return np.ascontiguousarray(np.concatenate([cam, gap, mask], axis=1))
