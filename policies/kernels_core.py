"""Scalar helpers and the Level 2 detector kernels of the controllers (numba), used by :mod:`.kernels`.

Split from :mod:`dogwalk_policies.kernels` for the 500-line limit. It, :mod:`.kernels` and
:mod:`.kernels_nav` are one kernel source set for the cache (``register_root`` below hashes all three),
so a kernel of one that inlines code of another never runs stale machine code.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env._jit_cache import register_root
from dogwalk_env.engine.tank import SONAR_OFFSET
from dogwalk_env.hulls import AUV_HULL

#: The controllers' kernel sources: a change to any of them starts a fresh cache for all.
KERNEL_FILES: Final[tuple[str, ...]] = ("kernels.py", "kernels_core.py", "kernels_nav.py")
register_root(Path(__file__).resolve().parent, KERNEL_FILES)

# Zone codes (strings in :mod:`policies.blocks`).
ZONE_SAFE: Final[int] = 0  # Omega_S
ZONE_INTEGRATION: Final[int] = 1  # Omega_I
ZONE_LOST: Final[int] = 2  # tag not in view
# Avoidance memory states.
AVOID_OFF: Final[int] = 0
AVOID_ACTIVE: Final[int] = 1
AVOID_HOLD: Final[int] = 2
#: The AUV hull's footprint in the sonar's frame (m), where the memory keeps its points (D11).
#: The sonar's offset ahead of the AUV's centre (m): the body yaws about its centre, not the sonar.
SONAR_X: Final[float] = float(SONAR_OFFSET[0])
HULL_HALF_LENGTH: Final[float] = 0.5 * AUV_HULL[0]
HULL_BOW: Final[float] = HULL_HALF_LENGTH - SONAR_X
HULL_STERN: Final[float] = -HULL_HALF_LENGTH - SONAR_X
HULL_HALF_BEAM: Final[float] = 0.5 * AUV_HULL[1]
#: A remembered point counts as in view (D11) when the sonar's nearest return is at most this much
#: nearer (m): its own return, within the sonar's range noise.
IN_VIEW_TOL: Final[float] = 0.05
#: Smallest sonar range used in alpha / d_O (m): guards a zero reading.
D_O_FLOOR: Final[float] = 1e-6
#: Tolerance of the weighting decision integral >= t_o (s): the window sum is k * dt, rounded.
T_O_TOL: Final[float] = 1e-9
#: Distance to the waypoint below which the path heading is not changed (m).
HEADING_DEADBAND: Final[float] = 0.5


# --------------------------------------------------------------------------------------------------
# Scalar helpers
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def clip(x: float, limit: float) -> float:
    """x clipped to [-limit, limit]."""
    return limit if x > limit else (-limit if x < -limit else x)


@nb.njit(cache=True)
def sign(x: float) -> float:
    """Sign of x with sign(0) = 0 (so Algorithm I never turns on d_W = 0)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@nb.njit(cache=True)
def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi) (float modulo with the divisor's sign, as Python's)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True)
def zone_code(x_n: float, y_n: float, detected: bool, safe_x: float, safe_y: float) -> int:
    """Omega_S (|x_n| <= safe_x and |y_n| <= safe_y), Omega_I (the rest of the image) or lost."""
    if not detected:
        return ZONE_LOST
    if abs(x_n) <= safe_x and abs(y_n) <= safe_y:
        return ZONE_SAFE
    return ZONE_INTEGRATION


# --------------------------------------------------------------------------------------------------
# Level 2 detector (eq. (7)) and the lambda the repulsion uses
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def lambda_update(sample_t: float, rel_yaw: float, fresh: bool, buf_t: np.ndarray, buf_y: np.ndarray,
                  buf_ok: np.ndarray, i: int, lam: float, flips: int, last_change: float, threshold: float,
                  window: float, t_1: float, min_samples: int) -> tuple:
    """Eq. (7) (docs/paper.md R3) as a filtered yaw rate: (turn seen, next slot, lam, flips, last_change).

    Only a fresh decoded sample (``fresh``: a new camera frame, not the held last detection) counts; the
    caller stores (sample_t, rel_yaw, 1) at slot ``i`` of the ring buffers when it is fresh. The relative
    yaw's rate is the least-squares slope over the fresh samples of the last ``window`` seconds (at least
    ``min_samples``, spanning at least half the window), and the change over t_1 is that slope times t_1:
    ``|change| >= threshold`` sets lambda = sign(change). A slope, not two raw samples, so tag-yaw noise
    averages down by about sqrt(n) (issue 11).
    """
    if not fresh:
        return False, i, lam, flips, last_change
    n = 0
    s_t = 0.0
    s_y = 0.0
    s_tt = 0.0
    s_ty = 0.0
    t_lo = 0.0
    for j in range(buf_t.shape[0]):
        if j == i:
            tj, yj = sample_t, rel_yaw
        elif buf_ok[j] > 0.5 and buf_t[j] >= sample_t - window - T_O_TOL:
            tj, yj = buf_t[j], buf_y[j]
        else:
            continue
        x = tj - sample_t  # <= 0; the yaw unwrapped about the newest sample
        y = wrap(yj - rel_yaw)
        n += 1
        s_t += x
        s_y += y
        s_tt += x * x
        s_ty += x * y
        t_lo = min(t_lo, x)
    nxt = (i + 1) % buf_t.shape[0]
    den = n * s_tt - s_t * s_t
    if n < min_samples or -t_lo < 0.5 * window - T_O_TOL or den <= 0.0:
        return False, nxt, lam, flips, last_change
    change = (n * s_ty - s_t * s_y) / den * t_1
    if abs(change) >= threshold:
        new_lam = 1.0 if change > 0.0 else -1.0
        if new_lam != lam:
            flips += 1
        return True, nxt, new_lam, flips, change
    return False, nxt, lam, flips, change


@nb.njit(cache=True)
def fresh_sample(t_now: float, detected: bool, age: float, has_age: bool, rel_yaw: float, x_n: float, y_n: float,
                 has_last: bool, last_t: float, last_yaw: float, last_x: float, last_y: float, dt: float) -> tuple:
    """(fresh, sample time): is this a new decoded frame, and when was it taken?

    With the camera's ``tag_age`` the sample is t_now - age, new when later than the last one; without it,
    a held detection repeats its pixel and yaw exactly, so an exact repeat is not new.
    """
    if not detected:
        return False, last_t
    if has_age:
        t_s = t_now - age
        return (not has_last) or t_s > last_t + 0.5 * dt, t_s
    same = has_last and rel_yaw == last_yaw and x_n == last_x and y_n == last_y
    return not same, t_now


@nb.njit(cache=True)
def repulsion_lambda(lam: float, lam_o: float, m_state: int, bearing: float, defer_bearing: float) -> float:
    """The lambda that eq. (4) and the held sway use: a flip reaches them only when it cannot turn the AUV
    into the obstacle it is passing (issue 11: most collisions came 1-3 s after a flip).

    While the memory holds (the obstacle abeam or beside the bow) the flip waits; while eq. (4) is active
    it waits unless the return is ahead (``|bearing| < defer_bearing``): an obstacle alongside is being
    passed, and a new side would sweep the AUV across it.
    """
    if m_state == AVOID_OFF or lam == lam_o:
        return lam
    if m_state == AVOID_HOLD or abs(bearing) >= defer_bearing:
        return lam_o
    return lam


# --------------------------------------------------------------------------------------------------
# Return memory (issue 11, D7): where the sonar last saw a close return, carried by the AUV's own motion
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def return_memory(d_o: float, bearing: float, side: float, mx: float, my: float, left: int, u: float, v: float,
                  r: float, dt: float, d_mem: float, b_mem: float, n_mem: int, x_back: float, shift_x: float = 0.0,
                  shift_y: float = 0.0) -> tuple:
    """(mx, my, left): the last close sonar return on ``side`` (+1 left, -1 right) in the body frame (FLU, m,
    sonar origin); one memory per side, so a wall seen on one side does not erase an obstacle on the other.

    A return within ``d_mem`` at ``|bearing| >= b_mem`` (toward the fan's edge: about to pass out of view
    beside the hull; a return ahead does not overwrite it) is stored as seen (the sonar's nearest point); out of the sonar's
    view the stored point is carried by the AUV's own motion, dead-reckoned from the velocity it commanded
    last step (``u``, ``v`` m/s: the env's velocity loop without a DVL tracks its command open loop) and the
    gyro's yaw rate ``r``, for ``n_mem`` steps or until it lies more than ``x_back`` behind. No pose, no map.
    ``shift_x``, ``shift_y`` (m per step of the point's age): D23's re-carry (:func:`kernels_nav.current_shift`).
    """
    if at_fan_edge(d_o, bearing, side, d_mem, b_mem):
        return d_o * math.cos(bearing), d_o * math.sin(bearing), n_mem
    if left <= 0:
        return mx, my, 0
    return carry_point(mx, my, left, u, v, math.cos(r * dt), math.sin(r * dt), dt, x_back, n_mem, shift_x, shift_y)


@nb.njit(cache=True)
def at_fan_edge(r: float, bearing: float, side: float, d_mem: float, b_mem: float) -> bool:
    """Whether a return (range ``r``, bearing) is one the memory stores on ``side``: within ``d_mem``
    (0 = off) at ``|bearing| >= b_mem``, on that side."""
    return d_mem > 0.0 and r <= d_mem and abs(bearing) >= b_mem and bearing * side > 0.0


@nb.njit(cache=True)
def carry_point(x: float, y: float, left: int, u: float, v: float, c: float, s: float, dt: float,
                x_back: float, n_mem: int = 0, shift_x: float = 0.0, shift_y: float = 0.0) -> tuple[float, float, int]:
    """A live remembered point (``left`` > 0 steps to go) one step on: moved by the AUV's velocity (u, v)
    and turned by its yaw over the step (c, s = cos, sin of r dt), dropped once ``x_back`` behind. D23:
    first re-carried by ``shift_x``, ``shift_y`` (m per step of its age, ``n_mem`` - ``left``;
    :func:`kernels_nav.current_shift`)."""
    age = n_mem - left
    x, y = x - shift_x * age, y - shift_y * age
    x, y = turn_point(x - u * dt + SONAR_X, y - v * dt, c, s)  # about the hull's centre, where it yaws
    x -= SONAR_X
    if x < -x_back:
        return x, y, 0
    return x, y, left - 1


@nb.njit(cache=True)
def turn_point(x: float, y: float, c: float, s: float) -> tuple[float, float]:
    """A point (x, y) of the body frame after the body turned by an angle of cosine c and sine s: the
    point turns the other way."""
    return c * x + s * y, -s * x + c * y


@nb.njit(cache=True)
def no_sway_toward(o_sway: float, v_sway: float, blocked_left: bool, blocked_right: bool,
                   visual_gain: float) -> tuple[float, float]:
    """(o_sway, v_sway) with no avoidance sway toward a side a remembered point blocks and the visual
    sway toward it scaled by ``visual_gain``, once however many memories block it (D7, D9)."""
    if (o_sway > 0.0 and blocked_left) or (o_sway < 0.0 and blocked_right):
        o_sway = 0.0
    if (v_sway > 0.0 and blocked_left) or (v_sway < 0.0 and blocked_right):
        v_sway *= visual_gain
    return o_sway, v_sway


@nb.njit(cache=True)
def hull_offset(x: float, y: float) -> tuple[float, float, float]:
    """(dx, dy, distance) from the hull's footprint's nearest point to a point (x, y from the sonar)."""
    dx = x - HULL_BOW if x > HULL_BOW else (x - HULL_STERN if x < HULL_STERN else 0.0)
    dy = y - HULL_HALF_BEAM if y > HULL_HALF_BEAM else (y + HULL_HALF_BEAM if y < -HULL_HALF_BEAM else 0.0)
    return dx, dy, math.hypot(dx, dy)


@nb.njit(cache=True)
def unseen_offset(x: float, y: float, left: int, d_o: float, fan_half: float) -> tuple[float, float, float]:
    """:func:`hull_offset` of a live remembered point (``left`` > 0 steps to go) the sonar cannot see
    now (out of the fan, or behind a nearer return ``d_o``); distance inf for any other (D11, D14)."""
    if left <= 0 or in_view(x, y, d_o, fan_half, IN_VIEW_TOL):
        return 0.0, 0.0, np.inf
    return hull_offset(x, y)


@nb.njit(cache=True)
def sway_barrier(sway: float, v: float, c_left: float, c_right: float, rate: float, v_scale: float) -> float:
    """D14: the sway command (normalised, ``v_scale`` m/s per unit) such that the AUV's own model
    velocity ``v`` (m/s, + left) closes on a side's nearest unseen remembered point (clearance c m) at
    most ``rate`` c: toward it at most that, and past it braking, the excess commanded away (without a
    DVL a stopped command does not stop the BlueROV2's sway: it coasts). The left point bounds the
    command from above, the right one from below; where the two bounds cross (both sides close), the
    command is their midpoint, the same rule for either side."""
    upper = barrier_bound(v, c_left, rate, v_scale)
    lower = -barrier_bound(-v, c_right, rate, v_scale)
    if upper < lower:
        return 0.5 * (upper + lower)
    return min(max(sway, lower), upper)


@nb.njit(cache=True)
def barrier_bound(toward: float, c: float, rate: float, v_scale: float) -> float:
    """D14's largest command toward a point at clearance ``c`` (inf: none) given the model velocity
    ``toward`` it (m/s): rate c / v_scale, or, moving toward it faster than rate c, minus the excess."""
    allowed = rate * c
    return -(toward - allowed) / v_scale if toward > allowed else allowed / v_scale


@nb.njit(cache=True)
def side_clearances(points: np.ndarray, d_o: float, fan_half: float, margin: float) -> tuple[float, float]:
    """(left, right) clearance (m) from the hull's footprint to the nearest live remembered point
    (x, y, steps left per row of ``points``) out of the sonar's view abreast of it (|y| > half beam)."""
    c_l, c_r = np.inf, np.inf
    for k in range(points.shape[0] // 3):
        y = points[3 * k + 1]
        if abs(y) <= HULL_HALF_BEAM:
            continue
        c = max(unseen_offset(points[3 * k], y, int(points[3 * k + 2]), d_o, fan_half)[2] - margin, 0.0)
        if y > 0.0:
            c_l = min(c_l, c)
        else:
            c_r = min(c_r, c)
    return c_l, c_r


@nb.njit(cache=True)
def point_push(x: float, y: float, left: int, d_o: float, fan_half: float, c_safe: float,
               gain: float) -> tuple[float, float]:
    """D11: the push (surge, sway, normalised) away from a live remembered point (x, y from the sonar,
    ``left`` > 0 steps to go) out of the sonar's view (outside the fan, or behind a return ``d_o``
    nearer than it), whose distance c to the hull's footprint is under ``c_safe``: ``gain`` (1 - c /
    c_safe) along the line from the point to the nearest point of the hull."""
    dx, dy, c = unseen_offset(x, y, left, d_o, fan_half)
    if c >= c_safe:  # also none when the point is not live or in view (c = inf)
        return 0.0, 0.0
    if c < 1e-9:  # on the hull (the memory is off by its dead reckoning): straight out sideways
        return 0.0, -gain if y > 0.0 else gain
    k = gain * (1.0 - c / c_safe) / c
    return -k * dx, -k * dy


@nb.njit(cache=True)
def memory_push(points: np.ndarray, d_o: float, fan_half: float, c_safe: float, gain: float,
                pooled: bool) -> tuple[float, float]:
    """D11's push (surge, sway, normalised) off the remembered points (x, y, steps left per row of
    ``points``): with ``pooled`` (D19) the strongest :func:`point_push` on each side of the hull (by the
    point's y now) plus the other side's, else their sum (Round 6-10). Pooled, the push does not grow
    with how densely the memory samples one face."""
    fx, fy = 0.0, 0.0
    lx, ly, l2, rx, ry, r2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for k in range(points.shape[0] // 3):
        gx, gy = point_push(points[3 * k], points[3 * k + 1], int(points[3 * k + 2]), d_o, fan_half, c_safe, gain)
        m2 = gx * gx + gy * gy
        if not pooled:
            fx, fy = fx + gx, fy + gy
        elif points[3 * k + 1] > 0.0 and m2 > l2:
            lx, ly, l2 = gx, gy, m2
        elif points[3 * k + 1] <= 0.0 and m2 > r2:
            rx, ry, r2 = gx, gy, m2
    if pooled:
        return lx + rx, ly + ry
    return fx, fy


@nb.njit(cache=True)
def reverse_room(room: float, u: float, rate: float, dt: float, cap: float) -> float:
    """D13: the water behind the stern the AUV has come through (m, at most ``cap``), one step on: its
    surge ``u`` (m/s, dead-reckoned) adds to it or uses it up, and a yaw of ``rate`` dt takes the stern
    HULL_HALF_LENGTH |rate| dt sideways out of its own track. 0 at the start: nothing behind was seen."""
    return max(0.0, min(cap, room + u * dt) - HULL_HALF_LENGTH * abs(rate) * dt)


@nb.njit(cache=True)
def model_velocity(vel: float, thrust: float, command: float, mass: float, d_lin: float, d_quad: float,
                   lag: float, dt: float, accel: float = 0.0) -> tuple[float, float, float]:
    """(velocity, thrust, mean velocity over the step) of one horizontal DoF as the AUV's own model
    predicts it (D8): the feed-forward thrust of the commanded velocity, (d_lin + d_quad |c|) c, reached
    through the thrusters' first-order lag, drives mass dv/dt = thrust - (d_lin + d_quad |v|) v (mass
    with added mass; Fossen 2021, eq. 6.63 for one DoF), 10 semi-implicit Euler substeps per control
    step (the env's default ``substeps``). Its own commands and its own model only: no sensor reading,
    no Coriolis coupling or thrust saturation. ``accel`` (m/s^2): the change of the current it estimates
    (D16) as its body turns, which the velocity through the water takes up (0: no current)."""
    target = (d_lin + d_quad * abs(command)) * command
    h = dt / 10.0
    total = 0.0
    for _ in range(10):
        thrust += (h / lag) * (target - thrust)
        vel += h * (thrust - (d_lin + d_quad * abs(vel)) * vel) / mass + h * accel
        total += vel
    return vel, thrust, total / 10.0


@nb.njit(cache=True)
def point_memory(old: np.ndarray, new: np.ndarray, r: float, bearing: float, side: float,
                 u: float, v: float, rate: float, dt: float, d_mem: float, b_mem: float, n_mem: int,
                 x_back: float, d_o: float, x_front: float, y_side: float, fan_half: float,
                 k_pts: int, spacing: float, blend: float, shift_x: float = 0.0,
                 shift_y: float = 0.0) -> tuple[float, float]:
    """D9 (Round 5): ``k_pts`` more remembered points per side, kept besides D7's one. Every live point
    (x, y, steps left in ``old``, written to ``new``) is carried as D7's is (:func:`carry_point`); the
    return D7 is fed (r, bearing), if it is at this side's fan edge, is stored by :func:`point_feed`
    (``spacing``, ``blend``: D19); ``shift_x``, ``shift_y``: D23's re-carry, as :func:`return_memory`'s.
    Returns (side if some point lies beside the hull unseen (nearest return ``d_o``) else 0, its x)."""
    c, sn = math.cos(rate * dt), math.sin(rate * dt)
    for k in range(k_pts):
        x, y, n = old[3 * k], old[3 * k + 1], int(old[3 * k + 2])
        if n > 0:
            x, y, n = carry_point(x, y, n, u, v, c, sn, dt, x_back, n_mem, shift_x, shift_y)
        new[3 * k], new[3 * k + 1], new[3 * k + 2] = x, y, n
    if at_fan_edge(r, bearing, side, d_mem, b_mem):
        point_feed(new, r, bearing, n_mem, k_pts, spacing, blend)
    for k in range(k_pts):
        b = memory_side(new[3 * k], new[3 * k + 1], int(new[3 * k + 2]), d_o, x_front, x_back, y_side, fan_half)
        if b != 0.0:
            return b, new[3 * k]
    return 0.0, 0.0


@nb.njit(cache=True)
def point_feed(new: np.ndarray, r: float, bearing: float, n_mem: int, k_pts: int, spacing: float,
               blend: float) -> None:
    """Store the return (r, bearing) in a side's D9 points ``new``: it refreshes the nearest live point
    within ``spacing`` m of it, moved to ``blend`` x its old place + (1 - blend) x the return, else
    takes the slot with the fewest steps left (D9, D12). The spacing is how far apart the points of a
    face the fan swept past are kept (D19: 0.1 m; Round 5-10: 0.3 m, where each new sighting moved one
    point along the face and the rest was lost); the blend averages a surface's repeated returns
    against the sonar's range noise (D19: 0.5; Round 5-10: 0, the return replaces the point)."""
    cx, cy = r * math.cos(bearing), r * math.sin(bearing)
    best, best_d, oldest, oldest_n = -1, spacing, 0, n_mem + 1
    for k in range(k_pts):
        n = int(new[3 * k + 2])
        if n > 0:
            d = math.hypot(new[3 * k] - cx, new[3 * k + 1] - cy)
            if d < best_d:
                best, best_d = k, d
        if n < oldest_n:
            oldest, oldest_n = k, n
    k = best if best >= 0 else oldest
    if best >= 0:
        cx, cy = blend * new[3 * k] + (1.0 - blend) * cx, blend * new[3 * k + 1] + (1.0 - blend) * cy
    new[3 * k], new[3 * k + 1], new[3 * k + 2] = cx, cy, n_mem


@nb.njit(cache=True)
def memory_side(mx: float, my: float, left: int, d_o: float, x_front: float, x_back: float, y_side: float,
                fan_half: float) -> float:
    """The side (+1 left, -1 right, 0 none) of a remembered return that lies beside the hull, within
    ``x_front`` ahead, ``x_back`` behind and ``y_side`` abeam, and that the sonar cannot see now: out of
    its fan (|bearing| > fan_half), or inside it but behind a nearer return (only the nearest is reported)."""
    if left <= 0 or mx > x_front or mx < -x_back or abs(my) > y_side:
        return 0.0
    if in_view(mx, my, d_o, fan_half, 0.0):
        return 0.0
    return 1.0 if my > 0.0 else -1.0


@nb.njit(cache=True)
def in_view(x: float, y: float, d_o: float, fan_half: float, tol: float) -> bool:
    """Whether the sonar sees a remembered point (x, y from the sonar): inside the fan (|bearing| <=
    fan_half) with no return nearer than its own distance less ``tol`` (only the nearest is reported)."""
    return abs(math.atan2(y, x)) <= fan_half and d_o >= math.hypot(x, y) - tol


# --------------------------------------------------------------------------------------------------
# Sonar sectors (Round 3): the nearest return per bearing sector of the fan (dogwalk_env sonar_sectors)
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def sector_centre(k: int, n: int, hfov: float) -> float:
    """Centre bearing of sector k of n across a fan of ``hfov`` (0 the rightmost, CCW + = left)."""
    return -0.5 * hfov + (k + 0.5) * (hfov / n)


@nb.njit(cache=True)
def sector_sides(sec: np.ndarray, hfov: float, b_guard: float, b_mem: float) -> tuple:
    """(nearest return left, right among the sectors centred at |bearing| >= b_guard; then per side, left
    first, the nearest return and its sector's centre bearing among those at |bearing| >= b_mem).
    Sector k of K spans bearings -hfov/2 + [k, k + 1] hfov / K (0 the rightmost, CCW + = left)."""
    n = sec.shape[0]
    g_l, g_r, m_l, m_r = np.inf, np.inf, np.inf, np.inf
    b_l, b_r = 0.0, 0.0
    for k in range(n):
        b = sector_centre(k, n, hfov)
        d = sec[k]
        if abs(b) >= b_guard:
            if b > 0.0:
                g_l = min(g_l, d)
            elif b < 0.0:
                g_r = min(g_r, d)
        if abs(b) >= b_mem:
            if b > 0.0 and d < m_l:
                m_l, b_l = d, b
            elif b < 0.0 and d < m_r:
                m_r, b_r = d, b
    return g_l, g_r, m_l, b_l, m_r, b_r


# --------------------------------------------------------------------------------------------------
# The ASV's Level 2 cue: Algorithm I and the stall yank (D17)
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def indicator_step(d_w: float, tag_in_integration: bool, left: int, cool: int, mu: float, fired: int,
                   d_wall_safe: float, turn_rate: float, n_turn: int, n_cool: int, yank_mu: float) -> tuple:
    """Algorithm I (docs/paper.md R4) with a cooldown, and D17's yank: (yaw increment, left, cool, mu, fired,
    yanked). With no turn or cooldown running, a side wall within d_wall_safe while the AUV's tag is in
    Omega_I turns the walker by mu = sign(d_W); else a yank asked for (``yank_mu`` = +-1; 0: none) turns it
    by yank_mu, so the wall's own turn wins a step both would fire in (Round 10)."""
    yanked = False
    if left == 0:
        if cool > 0:
            cool -= 1
        elif abs(d_w) <= d_wall_safe and tag_in_integration and d_w != 0.0:
            mu = sign(d_w)
            left = n_turn
            fired += 1
        elif yank_mu != 0.0:
            mu, left, fired, yanked = yank_mu, n_turn, fired + 1, True
    if left > 0:
        left -= 1
        if left == 0:
            cool = n_cool
        return mu * turn_rate, left, cool, mu, fired, yanked
    return 0.0, left, cool, mu, fired, yanked


@nb.njit(cache=True)
def stall_update(d_wp: float, best: float, count: int, restart: bool, progress: float) -> tuple[float, int]:
    """D17: (best distance to the waypoint, control steps since it was last bettered by ``progress`` m).

    ``d_wp`` is the ASV's LiDAR-localised distance to its planner's waypoint; ``restart`` (the planner
    moved on, or the first step) starts the count afresh from ``d_wp``.
    """
    if restart or d_wp < best - progress:
        return d_wp, 0
    return best, count + 1


@nb.njit(cache=True)
def obstacle_repulsion(d_o: float, d_safe: float, alpha: float, o_x: float, o_y: float, lam: float) -> tuple:
    """O u^U (eq. (4), docs/paper.md R1-R2): (surge, sway) when d_O <= d^U_S, else (0, 0)."""
    if d_o > d_safe:
        return 0.0, 0.0
    mag = alpha / max(d_o, D_O_FLOOR)
    return -min(mag, o_x), lam * min(mag, o_y)


@nb.njit(cache=True)
def held_repulsion(o_y: float, lam: float) -> tuple:
    """O u^U while the avoidance memory holds: no surge, sway lambda * Xi^U_max|y."""
    return 0.0, lam * o_y
