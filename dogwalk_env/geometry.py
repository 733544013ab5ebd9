"""Numba geometry kernels: rotations, 2D ray casts, occlusion segments and footprint clearances.

Conventions (README, "Frames"): world x along the tank, y across, z up, surface z = 0; the tank interior is
0 <= x <= length, 0 <= y <= width. Yaw is counter-clockwise about +z. Body frame FLU with
R_world_from_body = Rz(yaw) @ Ry(pitch) @ Rx(roll).

Obstacles are a float64 array [n, 8], one row per obstacle (n may be 0):
    [shape, x, y, hx, hy, z_min, z_max, yaw]
shape 0 = vertical cylinder (hx = radius, yaw ignored); shape 1 = box with half sizes hx, hy along its
own axes, its own x axis rotated by yaw CCW from world x. The obstacle occupies z_min <= z <= z_max.

Every kernel is pure (inputs are never written), float64 and allocation-free except where it returns
an array. Private ``_`` helpers take scalars so the sensor kernels can call them in tight loops.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# Column indices of a packed obstacle row and the shape codes (layout.OBSTACLE; README, "Frames").
from dogwalk_env.layout import (  # noqa: F401  (re-exported: the obstacle row's names)
    OBS_HX,
    OBS_HY,
    OBS_SHAPE,
    OBS_X,
    OBS_Y,
    OBS_YAW,
    OBS_ZMAX,
    OBS_ZMIN,
    SHAPE_BOX,
    SHAPE_CYLINDER,
)
from dogwalk_env.physics.fossen import rzyx

_TWO_PI = 2.0 * math.pi
# Direction components below this are treated as parallel to a slab/wall (avoids 1/0 in the slab test).
_PARALLEL_EPS = 1e-12


# --------------------------------------------------------------------------------------------------
# Rotations and angles
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def rot_world_from_body(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_world_from_body = Rz(yaw) @ Ry(pitch) @ Rx(roll): Fossen's R_zyx (eq. 2.18), which holds for any
    right-handed frame pair, here the tank frame (z up) and the FLU body frame."""
    return rzyx(roll, pitch, yaw)


@nb.njit(cache=True)
def _cos_sin(a: float) -> tuple[float, float]:
    """(cos a, sin a); an exact zero (a level robot's roll and pitch) skips the calls: cos(+-0) = 1 and
    sin(+-0) = +-0 exactly, so the result is the same bit for bit."""
    if a == 0.0:
        return 1.0, a
    return math.cos(a), math.sin(a)


@nb.njit(cache=True)
def euler_cos_sin(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float, float, float]:
    """(cos, sin) of roll, pitch and yaw, flattened (:func:`_cos_sin` each)."""
    cr, sr = _cos_sin(roll)
    cp, sp = _cos_sin(pitch)
    cy, sy = _cos_sin(yaw)
    return cr, sr, cp, sp, cy, sy


@nb.njit(cache=True)
def pose_cos_sin(pose: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """:func:`euler_cos_sin` of a pose's roll, pitch and yaw (entries 3, 4, 5)."""
    return euler_cos_sin(pose[3], pose[4], pose[5])


@nb.njit(cache=True)
def _rotate(
    roll: float, pitch: float, yaw: float, vx: float, vy: float, vz: float
) -> tuple[float, float, float]:
    """R_world_from_body @ v without building the matrix; returns a 3-tuple."""
    return _rotate_cs(*euler_cos_sin(roll, pitch, yaw), vx, vy, vz)


@nb.njit(cache=True)
def _rotate_cs(
    cr: float, sr: float, cp: float, sp: float, cy: float, sy: float, vx: float, vy: float, vz: float
) -> tuple[float, float, float]:
    """:func:`_rotate` from the cos/sin of roll, pitch and yaw."""
    # Rx(roll) then Ry(pitch) then Rz(yaw), applied right to left.
    y1 = cr * vy - sr * vz
    z1 = sr * vy + cr * vz
    x2 = cp * vx + sp * z1
    z2 = -sp * vx + cp * z1
    return cy * x2 - sy * y1, sy * x2 + cy * y1, z2


@nb.njit(cache=True)
def _rotate_transpose(
    roll: float, pitch: float, yaw: float, vx: float, vy: float, vz: float
) -> tuple[float, float, float]:
    """R_world_from_body.T @ v (world vector into the body frame); returns a 3-tuple."""
    return _rotate_transpose_cs(*euler_cos_sin(roll, pitch, yaw), vx, vy, vz)


@nb.njit(cache=True)
def _rotate_transpose_cs(
    cr: float, sr: float, cp: float, sp: float, cy: float, sy: float, vx: float, vy: float, vz: float
) -> tuple[float, float, float]:
    """:func:`_rotate_transpose` from the cos/sin of roll, pitch and yaw."""
    # Rx(-roll) Ry(-pitch) Rz(-yaw), applied right to left.
    x1 = cy * vx + sy * vy
    y1 = -sy * vx + cy * vy
    x2 = cp * x1 - sp * vz
    z2 = sp * x1 + cp * vz
    return x2, cr * y1 + sr * z2, -sr * y1 + cr * z2


@nb.njit(cache=True)
def wrap_angle(a: float) -> float:
    """Wrap an angle (rad) to [-pi, pi); an angle already inside comes back unchanged."""
    if -math.pi <= a < math.pi:
        return a
    w = a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)
    # Rounding in the floor product can land exactly on +pi (or a hair outside the interval).
    if w >= math.pi:
        w -= _TWO_PI
    elif w < -math.pi:
        w += _TWO_PI
    return w


# --------------------------------------------------------------------------------------------------
# Footprint tests (scalar helpers)
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def _in_footprint(x: float, y: float, row: np.ndarray) -> bool:
    """Is (x, y) inside (or on) the obstacle's horizontal footprint?"""
    rx = x - row[OBS_X]
    ry = y - row[OBS_Y]
    if row[OBS_SHAPE] == SHAPE_CYLINDER:
        r = row[OBS_HX]
        return rx * rx + ry * ry <= r * r
    c, s = math.cos(row[OBS_YAW]), math.sin(row[OBS_YAW])
    return abs(c * rx + s * ry) <= row[OBS_HX] and abs(-s * rx + c * ry) <= row[OBS_HY]


@nb.njit(cache=True)
def _circle_interval(rx: float, ry: float, dx: float, dy: float, rad: float) -> tuple[float, float]:
    """Interval [s_in, s_out] where |r + s d| <= rad (r = origin - centre; d need not be unit).

    Roots of |r + s d|^2 = rad^2, i.e. a s^2 + 2 b s + c = 0 (docs/model.md M4). s_in > s_out
    means a miss.
    """
    a = dx * dx + dy * dy
    b = rx * dx + ry * dy
    c = rx * rx + ry * ry - rad * rad
    if a < _PARALLEL_EPS:
        if c <= 0.0:
            return -np.inf, np.inf
        return np.inf, -np.inf
    disc = b * b - a * c
    if disc < 0.0:
        return np.inf, -np.inf
    sq = math.sqrt(disc)
    return (-b - sq) / a, (-b + sq) / a


@nb.njit(cache=True)
def _box_interval_local(
    lx: float, ly: float, ldx: float, ldy: float, hx: float, hy: float
) -> tuple[float, float]:
    """Slab test in the box frame: interval where |lx + s ldx| <= hx and |ly + s ldy| <= hy."""
    s_in = -np.inf
    s_out = np.inf
    if abs(ldx) < _PARALLEL_EPS:
        if abs(lx) > hx:
            return np.inf, -np.inf
    else:
        s1 = (-hx - lx) / ldx
        s2 = (hx - lx) / ldx
        if s1 > s2:
            s1, s2 = s2, s1
        s_in = s1
        s_out = s2
    if abs(ldy) < _PARALLEL_EPS:
        if abs(ly) > hy:
            return np.inf, -np.inf
    else:
        s1 = (-hy - ly) / ldy
        s2 = (hy - ly) / ldy
        if s1 > s2:
            s1, s2 = s2, s1
        s_in = max(s_in, s1)
        s_out = min(s_out, s2)
    return s_in, s_out


@nb.njit(cache=True)
def _footprint_interval(
    ox: float, oy: float, dx: float, dy: float, row: np.ndarray
) -> tuple[float, float]:
    """Parameter interval [s_in, s_out] where o + s*d lies inside the footprint (any real s).

    d need not be unit. Returns (s_in, s_out); s_in > s_out means the line misses the footprint.
    """
    rx = ox - row[OBS_X]
    ry = oy - row[OBS_Y]
    if row[OBS_SHAPE] == SHAPE_CYLINDER:
        return _circle_interval(rx, ry, dx, dy, row[OBS_HX])
    # Box: rotate the origin and direction by -yaw into the box frame.
    cs, sn = math.cos(row[OBS_YAW]), math.sin(row[OBS_YAW])
    return _box_interval_local(
        cs * rx + sn * ry, -sn * rx + cs * ry, cs * dx + sn * dy, -sn * dx + cs * dy,
        row[OBS_HX], row[OBS_HY],
    )


# --------------------------------------------------------------------------------------------------
# Ray casts
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def ray_obstacle_2d(ox: float, oy: float, dx: float, dy: float, obs_row: np.ndarray) -> float:
    """Distance t >= 0 along the unit ray (dx, dy) from (ox, oy) to the obstacle footprint.

    Circle: smallest root of |o + t d - c|^2 = r^2; box: slab test in the box frame. Returns 0.0 when
    the origin is inside the footprint and np.inf when the ray misses it. The z range is ignored.
    """
    s_in, s_out = _footprint_interval(ox, oy, dx, dy, obs_row)
    if s_in > s_out or s_out < 0.0:
        return np.inf
    return max(s_in, 0.0)


@nb.njit(cache=True)
def ray_walls_2d(ox: float, oy: float, dx: float, dy: float, length: float, width: float) -> float:
    """Distance along the unit ray (dx, dy) from an interior point to the tank wall.

    Walls are x = 0, x = length, y = 0, y = width. The result is clamped at 0 for an origin outside
    the tank; np.inf for a zero direction.
    """
    t = np.inf
    if dx > _PARALLEL_EPS:
        t = (length - ox) / dx
    elif dx < -_PARALLEL_EPS:
        t = -ox / dx
    if dy > _PARALLEL_EPS:
        t = min(t, (width - oy) / dy)
    elif dy < -_PARALLEL_EPS:
        t = min(t, -oy / dy)
    return max(t, 0.0)


# --------------------------------------------------------------------------------------------------
# Occlusion
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def _segment_blocked_xyz(
    x0: float, y0: float, z0: float, x1: float, y1: float, z1: float, obstacles: np.ndarray
) -> bool:
    """Scalar form of segment_blocked: segment (x0, y0, z0) -> (x1, y1, z1)."""
    dx = x1 - x0
    dy = y1 - y0
    dz = z1 - z0
    for i in range(obstacles.shape[0]):
        row = obstacles[i]
        # The footprint first: between the robots' cameras and tags the segment is short and nearly
        # vertical, so most obstacles miss it horizontally (a cylinder's discriminant is negative).
        s_in, s_out = _footprint_interval(x0, y0, dx, dy, row)
        if s_in > s_out or s_out < 0.0 or s_in > 1.0:
            continue
        # Interval of s in [0, 1] where z(s) = z0 + s dz lies in [z_min, z_max].
        if abs(dz) < _PARALLEL_EPS:
            if z0 < row[OBS_ZMIN] or z0 > row[OBS_ZMAX]:
                continue
            lo = 0.0
            hi = 1.0
        else:
            sa = (row[OBS_ZMIN] - z0) / dz
            sb = (row[OBS_ZMAX] - z0) / dz
            if sa > sb:
                sa, sb = sb, sa
            lo = max(sa, 0.0)
            hi = min(sb, 1.0)
            if lo > hi:
                continue
        if max(lo, s_in) <= min(hi, s_out):
            return True
    return False


@nb.njit(cache=True)
def segment_blocked(p0: np.ndarray, p1: np.ndarray, obstacles: np.ndarray) -> bool:
    """Does the 3D segment p0 -> p1 pass through any obstacle prism (footprint x [z_min, z_max])?

    The xy-inside parameter interval is intersected with the z-inside interval and with [0, 1];
    touching counts as blocked (closed intervals).
    """
    return _segment_blocked_xyz(p0[0], p0[1], p0[2], p1[0], p1[1], p1[2], obstacles)


@nb.njit(cache=True)
def point_in_obstacles(x: float, y: float, z: float, obstacles: np.ndarray) -> bool:
    """Is the world point (x, y, z) inside (or on the surface of) any obstacle?"""
    for i in range(obstacles.shape[0]):
        row = obstacles[i]
        if row[OBS_ZMIN] <= z <= row[OBS_ZMAX] and _in_footprint(x, y, row):
            return True
    return False


# --------------------------------------------------------------------------------------------------
# Clearances
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def _point_rect_distance(
    px: float, py: float, cx: float, cy: float, c: float, s: float, hl: float, hw: float
) -> float:
    """Distance from a point to a solid oriented rectangle (0 inside): clamp in the rectangle frame."""
    rx = px - cx
    ry = py - cy
    lx = c * rx + s * ry
    ly = -s * rx + c * ry
    ex = max(abs(lx) - hl, 0.0)
    ey = max(abs(ly) - hw, 0.0)
    return math.sqrt(ex * ex + ey * ey)


@nb.njit(cache=True)
def _rect_rect_distance(
    ax: float, ay: float, ac: float, as_: float, ahl: float, ahw: float,
    bx: float, by: float, bc: float, bs: float, bhl: float, bhw: float,
) -> float:
    """Exact distance between two solid oriented rectangles (0 if they touch or overlap).

    Overlap by the separating axis theorem on the four edge normals. For disjoint convex polygons the
    closest pair always includes a vertex of one polygon, so the distance is the minimum over the eight
    vertex-to-rectangle distances (each exact by clamping).
    """
    tx = bx - ax
    ty = by - ay
    # SAT: axes are A's (ac, as_), (-as_, ac) and B's (bc, bs), (-bs, bc).
    cuu = abs(ac * bc + as_ * bs)  # |uA . uB|
    cuv = abs(-ac * bs + as_ * bc)  # |uA . vB|
    cvu = abs(-as_ * bc + ac * bs)  # |vA . uB|
    cvv = abs(as_ * bs + ac * bc)  # |vA . vB|
    separated = (
        abs(tx * ac + ty * as_) > ahl + bhl * cuu + bhw * cuv
        or abs(-tx * as_ + ty * ac) > ahw + bhl * cvu + bhw * cvv
        or abs(tx * bc + ty * bs) > bhl + ahl * cuu + ahw * cvu
        or abs(-tx * bs + ty * bc) > bhw + ahl * cuv + ahw * cvv
    )
    if not separated:
        return 0.0
    best = np.inf
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            # Vertex of A against B.
            vx = ax + sx * ahl * ac - sy * ahw * as_
            vy = ay + sx * ahl * as_ + sy * ahw * ac
            best = min(best, _point_rect_distance(vx, vy, bx, by, bc, bs, bhl, bhw))
            # Vertex of B against A.
            wx = bx + sx * bhl * bc - sy * bhw * bs
            wy = by + sx * bhl * bs + sy * bhw * bc
            best = min(best, _point_rect_distance(wx, wy, ax, ay, ac, as_, ahl, ahw))
    return best


@nb.njit(cache=True)
def footprint_clearance(
    x: float, y: float, yaw: float, half_l: float, half_w: float, z_lo: float, z_hi: float,
    obstacles: np.ndarray,
) -> float:
    """Minimum horizontal distance from the robot's oriented rectangle to the obstacles (m).

    Only obstacles whose [z_min, z_max] overlaps [z_lo, z_hi] count. 0.0 when touching/overlapping,
    np.inf when no obstacle overlaps in z. Rectangle-circle: clamp the circle centre in the robot
    frame; rectangle-rectangle: exact convex-polygon distance (_rect_rect_distance).
    """
    return footprint_clearance_cs(x, y, math.cos(yaw), math.sin(yaw), half_l, half_w, z_lo, z_hi, obstacles)


@nb.njit(cache=True)
def footprint_clearance_cs(
    x: float, y: float, c: float, s: float, half_l: float, half_w: float, z_lo: float, z_hi: float,
    obstacles: np.ndarray,
) -> float:
    """:func:`footprint_clearance` from the cos and sin of the yaw."""
    best = np.inf
    for i in range(obstacles.shape[0]):
        row = obstacles[i]
        if row[OBS_ZMAX] < z_lo or row[OBS_ZMIN] > z_hi:
            continue
        if row[OBS_SHAPE] == SHAPE_CYLINDER:
            d = _point_rect_distance(row[OBS_X], row[OBS_Y], x, y, c, s, half_l, half_w) - row[OBS_HX]
            d = max(d, 0.0)
        else:
            d = _rect_rect_distance(
                x, y, c, s, half_l, half_w,
                row[OBS_X], row[OBS_Y], math.cos(row[OBS_YAW]), math.sin(row[OBS_YAW]),
                row[OBS_HX], row[OBS_HY],
            )
        if d < best:
            best = d
            if best == 0.0:
                return 0.0
    return best


@nb.njit(cache=True)
def wall_clearance(
    x: float, y: float, yaw: float, half_l: float, half_w: float, length: float, width: float
) -> float:
    """Minimum signed distance from the rectangle's corners to the four walls (negative = outside).

    The extreme corner along world x sits at x +- (half_l |cos| + half_w |sin|), likewise along y, so
    the corner minimum needs no loop.
    """
    return wall_clearance_cs(x, y, math.cos(yaw), math.sin(yaw), half_l, half_w, length, width)


@nb.njit(cache=True)
def wall_clearance_cs(
    x: float, y: float, cos_yaw: float, sin_yaw: float, half_l: float, half_w: float, length: float, width: float
) -> float:
    """:func:`wall_clearance` from the cos and sin of the yaw."""
    c = abs(cos_yaw)
    s = abs(sin_yaw)
    ex = half_l * c + half_w * s
    ey = half_l * s + half_w * c
    return min(min(x - ex, length - x - ex), min(y - ey, width - y - ey))
