"""The attitude convention, written out here once, independent of simbridge's and the companion's
own rotation code."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray


def rotation(roll_rad: float = 0.0, pitch_rad: float = 0.0, yaw_rad: float = 0.0) -> NDArray[Any]:
    """Body FRD -> NED, ZYX Euler angles (yaw clockwise from north, pitch nose up, roll right
    wing down), as the product of the three elementary rotations."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    r: NDArray[Any] = rz @ ry @ rx
    return r
