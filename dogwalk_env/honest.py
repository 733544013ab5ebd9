"""Sensor kernels of the "honest" preset (``EnvConfig.preset``, the default; issue 11): the readings as the
robots' real sensors would give them, where :mod:`dogwalk_env.sensors` gives the ideal ones that the "ideal"
preset keeps. ``engine.tank.sense_into`` picks per reading by the packed ``preset`` parameter.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.geometry import _rotate_cs, _rotate_transpose_cs, wrap_angle

#: Side of the square AprilTag (m), the EnvConfig ``tag_size`` default. Not stated by the authors
#: (docs/model.md): a documented choice, a 16 cm tag that fits the BlueROV2's and the MallARD's tops.
TAG_SIZE: Final[float] = 0.16
#: Smallest cosine of the viewing angle in the tag yaw noise (a tag seen edge-on is not decoded anyway).
_MIN_COS_VIEW = 0.1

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


@nb.njit(cache=True)
def tag_corners_view(
    wx: float, wy: float, wz: float, cr: float, sr: float, cp: float, sp: float, cyo: float, syo: float,
    cam_axes: np.ndarray, ctr: float, str_: float, ctp: float, stp: float, cty: float, sty: float,
    half_size: float, fx: float, fy: float, cx: float, cy: float, width: float, height: float,
) -> tuple[bool, float, float]:
    """(all four corners in the image, cos of the viewing angle, camera-to-tag distance) of the tag as a
    square of side 2 half_size in the target's body x-y plane, centred at its tag mount (the "honest"
    camera: an AprilTag decodes only with its whole border in the image).

    (wx, wy, wz): the camera-to-tag-centre vector in the world frame, as ``sensors.tag_measurement_cs``
    returns it; (cr, ..., syo) the observer's and (ctr, ..., sty) the target's cos/sin of roll, pitch and
    yaw. Projection as ``sensors.tag_measurement_cs``; a corner counts when Z_c > 0 and (u, v) in
    [0, width) x [0, height). The viewing angle is between the line of sight and the tag's normal (the
    target's body z axis): 0 when the camera looks straight at it.
    """
    dist = math.sqrt(wx * wx + wy * wy + wz * wz)
    nx, ny, nz = _rotate_cs(ctr, str_, ctp, stp, cty, sty, 0.0, 0.0, 1.0)
    cos_view = abs(nx * wx + ny * wy + nz * wz) / dist if dist > 0.0 else 1.0
    inside = True
    for j in range(4):
        ax = half_size if j == 0 or j == 3 else -half_size
        ay = half_size if j < 2 else -half_size
        px, py, pz = _rotate_cs(ctr, str_, ctp, stp, cty, sty, ax, ay, 0.0)
        bx, by, bz = _rotate_transpose_cs(cr, sr, cp, sp, cyo, syo, wx + px, wy + py, wz + pz)
        xc = cam_axes[0, 0] * bx + cam_axes[1, 0] * by + cam_axes[2, 0] * bz
        yc = cam_axes[0, 1] * bx + cam_axes[1, 1] * by + cam_axes[2, 1] * bz
        zc = cam_axes[0, 2] * bx + cam_axes[1, 2] * by + cam_axes[2, 2] * bz
        if zc <= 0.0:
            inside = False
            break
        u = cx + fx * xc / zc
        v = cy + fy * yc / zc
        if u < 0.0 or u >= width or v < 0.0 or v >= height:
            inside = False
            break
    return inside, cos_view, dist


@nb.njit(cache=True)
def tag_yaw_sigma(pixel_sd: float, dist: float, focal: float, tag_size: float, cos_view: float) -> float:
    """Standard deviation (rad) of the "honest" camera's tag yaw: the in-plane angle of a side of l px
    whose two ends each carry pixel_sd of corner noise is off by about sqrt(2) pixel_sd / l, and the
    tag's side spans l = focal tag_size cos(view) / dist px (foreshortened by the viewing angle). So it
    grows linearly with range and as 1 / cos of the viewing angle (floored at 0.1). At 1.3 m, straight
    on, 2 px, f = 381 px, 16 cm: 0.060 rad (the ideal preset's fixed tag_yaw_noise is 0.02).
    """
    return math.sqrt(2.0) * pixel_sd * dist / (focal * tag_size * max(cos_view, _MIN_COS_VIEW))
