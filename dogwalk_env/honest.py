"""Sensor kernels of the "honest" preset (``EnvConfig.preset``, issue 11): the readings as the robots'
real sensors would give them, where :mod:`dogwalk_env.sensors` gives the ideal ones the "ideal" preset
(the default) keeps. ``engine.tank.sense_into`` picks per reading by the packed ``preset`` parameter.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.geometry import wrap_angle

#: Beams per wall: the two bracketing the wall normal (as ``sensors.lidar_nearest_wall``).
_LIDAR_WINDOW = 2
#: Half-width (rad) of the side sectors of :func:`lidar_side_wall`: a wall counts as on the side when its
#: normal from the ASV lies within 45 deg of the body's lateral axis (bearing +-90 deg).
LIDAR_SIDE_HALF_WINDOW: Final[float] = 0.25 * math.pi


@nb.njit(cache=True)
def lidar_side_wall(
    x: float, y: float, yaw: float, n_beams: int, r_max: float, length: float, width: float
) -> float:
    """d_W as the paper means it (the "honest" preset): the nearest wall on the ASV's left or right side.

    A wall counts when its normal from the ASV (the direction of its nearest point) has a bearing b
    from the heading with | |b| - pi/2 | <= LIDAR_SIDE_HALF_WINDOW (45 deg): the sectors [45, 135] deg
    (left) and [-135, -45] deg (right). The walls ahead and behind (normals within 45 deg of the
    heading or its reverse) are left out, whatever their distance; at a diagonal heading (every normal
    at +-45 or +-135 deg) all four count. The window is the lateral half of the scan: the two walls
    the ASV's sway acts against, so the paper's wall term (docs/paper.md R4) keeps the ASV off the
    corridor's sides and never pushes it sideways from the end wall it drives towards.
    Each wall's range is the LiDAR's nearest return from that wall's line: the shorter of d / cos(delta)
    over the two beams bracketing its normal (beams as :func:`lidar_wall_distance`; d the perpendicular
    distance, delta the beam's angle from the normal), as a line fit of the scan's wall segments gives
    it, so a beam that grazes a corner never lends an end wall's return to a side. Sign by side, as
    today's convention (README, "Observations"): NEGATIVE for a wall on the left (b > 0), POSITIVE on
    the right. +r_max if no side wall is within r_max.
    """
    step = 2.0 * math.pi / n_beams
    best_r = np.inf
    best_sign = 1.0
    for w in range(4):
        b = wrap_angle(0.5 * math.pi * w - yaw)  # bearing of wall w's normal from the heading
        if abs(abs(b) - 0.5 * math.pi) > LIDAR_SIDE_HALF_WINDOW + 1e-12:
            continue
        d = max(length - x if w == 0 else (width - y if w == 1 else (x if w == 2 else y)), 0.0)
        f = (0.5 * math.pi * w - (yaw - math.pi)) / step
        f -= n_beams * math.floor(f / n_beams)
        i0 = int(math.floor(f))
        for k in range(_LIDAR_WINDOW):
            a = (yaw - math.pi) + step * ((i0 + k) % n_beams)  # the beam's world angle
            c = math.cos(a - 0.5 * math.pi * w)
            r = d / c if c > 0.0 else np.inf
            if r < best_r:
                best_r = r
                best_sign = -1.0 if b > 0.0 else 1.0
    if best_r >= r_max:
        return r_max
    return best_sign * best_r
