"""The AUV's own navigation kernels (numba), used by :mod:`.kernels`: the water around where it was
launched (D15) and the water current its sonar shows (D16), docs/controllers.md Round 8; steering over
the ground in it (D20, Round 12), the wall beside it (D21, Round 13), the side with more room (D22,
Round 15) and the dead-reckoned points re-carried by the current's latest estimate (D23, Round 16).

Split from :mod:`.kernels_core` for the file-length limit (about 500 lines); one kernel source set with it and
:mod:`.kernels` (``kernels_core.KERNEL_FILES``), so an edit here starts a fresh cache for all three.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_policies.kernels_core import (HULL_HALF_BEAM, HULL_HALF_LENGTH, SONAR_X, barrier_bound, sector_centre,
                                           turn_point, wrap)

#: D16 reads a return nearer than this (m; the sonar reads 4 m for nothing) within this bearing (rad;
#: inside the +-65 deg fan, where the nearest return is a surface's nearest point, not the fan's edge;
#: another aperture moves it with the edge, :func:`inner_bearing`).
SONAR_FAR: Final[float] = 3.9
SONAR_INNER: Final[float] = 0.9
#: The aperture SONAR_INNER and the controllers' edge-relative bearings were set for (rad; the env's default).
SONAR_HFOV_SET: Final[float] = math.radians(130.0)
#: D16's window (steps): the range to one static surface is compared over this many steps, so the
#: sonar's range noise (0.03 m) shows as ~0.03 m / 1.9 s in the rate, not 0.03 m / 0.1 s.
CURRENT_WINDOW: Final[int] = 20
#: D16: a step's range residual jumping more than this (m) is a new surface: the window starts again
#: (D21: its wall point's jump along the wall's normal).
CURRENT_GATE: Final[float] = 0.15
#: D16: nor may its bearing jump more than this (rad): another surface at a like range.
CURRENT_TURN: Final[float] = 0.1
#: D16's state slots (the AUV state's ``cur_*``): gyro heading, the fit's sums (e e', e m), the range
#: residual's accumulator, valid steps, ring head, the estimate in the body frame, the last bearing; then
#: the ring of CURRENT_WINDOW residuals.
CURRENT_SLOTS: Final[tuple[str, ...]] = ("psi", "a11", "a12", "a22", "b1", "b2", "acc", "n", "head", "cx", "cy",
                                         "bearing", "mm", "readings")
(C_PSI, C_A11, C_A12, C_A22, C_B1, C_B2, C_ACC, C_N, C_HEAD, C_CX, C_CY, C_BEARING, C_MM,
 C_READINGS) = range(len(CURRENT_SLOTS))
C_RING: Final[int] = len(CURRENT_SLOTS)


@nb.njit(cache=True)
def footprint_corner(k: int) -> tuple[float, float]:
    """Corner ``k`` (0-3: bow left, bow right, stern left, stern right) of the hull's footprint, from its
    centre (m, FLU)."""
    return (HULL_HALF_LENGTH if k < 2 else -HULL_HALF_LENGTH), (HULL_HALF_BEAM if k % 2 == 0 else -HULL_HALF_BEAM)


LAUNCH_AGE: Final[int] = 3  # D15's slots: launch point x, y, heading, then its age in steps (D23)


@nb.njit(cache=True)
def launch_guard(old: np.ndarray, new: np.ndarray, surge: float, sway: float, u: float, v: float, rate: float,
                 dt: float, radius: float, gain: float, u_scale: float, v_scale: float,
                 bounds: np.ndarray, shift_x: float = 0.0, shift_y: float = 0.0) -> tuple[float, float]:
    """D15: (surge, sway) such that no hull corner behind the launch point's beam line moves further than
    ``radius`` (m) from it faster than ``gain`` x its margin (m/s), by the AUV's own model velocity (u, v)
    and the gyro's ``rate``: its sonar looks ahead, so the water behind and beside where it was launched
    is unseen. ``old``/``new``: the launch point (x, y from the hull's centre, m), heading (rad from the
    bow) and age (steps), carried by the same dead reckoning as the memory (with D23's re-carry ``shift_x``,
    ``shift_y``, m per step of age); all zero at the start. The command is the nearest (in m/s) that keeps
    every corner's bound (:func:`nearest_within`); ``bounds`` is a [4, 3] scratch array for them (the
    caller's, so the step path allocates nothing)."""
    age = old[LAUNCH_AGE]
    x, y = turn_point(old[0] - shift_x * age - u * dt, old[1] - shift_y * age - v * dt, math.cos(rate * dt),
                      math.sin(rate * dt))
    phi = wrap(old[2] - rate * dt)
    new[0], new[1], new[2], new[LAUNCH_AGE] = x, y, phi, age + 1.0
    cu, cv = surge * u_scale, sway * v_scale  # m/s, where the bounds are
    if not behind_launch(new):  # past the launch line (most of an episode): nothing to bound
        return cu / u_scale, cv / v_scale
    ax, ay = math.cos(phi), math.sin(phi)
    # bounds rows 0..n-1: per corner behind the line, outward direction (x, y), largest command along it
    n = 0
    for k in range(4):
        px, py = footprint_corner(k)
        wx, wy = px - x, py - y
        d = math.hypot(wx, wy)
        if wx * ax + wy * ay >= 0.0 or d < 1e-9:  # ahead of the launch line: the sonar looked there
            continue
        ex, ey = wx / d, wy / d
        toward = (u - rate * py) * ex + (v + rate * px) * ey  # the corner's own velocity, yaw included
        bounds[n, 0], bounds[n, 1], bounds[n, 2] = ex, ey, barrier_bound(toward, radius - d, gain, 1.0)
        n += 1
    cu, cv = nearest_within(cu, cv, bounds, n)
    return cu / u_scale, cv / v_scale


@nb.njit(cache=True)
def behind_launch(launch: np.ndarray) -> bool:
    """D15: whether a footprint corner lies behind the beam line of the launch point (``launch``: x, y
    from the hull's centre, m, and heading, rad from the bow, as :func:`launch_guard` carries them)."""
    ax, ay = math.cos(launch[2]), math.sin(launch[2])
    for k in range(4):
        px, py = footprint_corner(k)
        if (px - launch[0]) * ax + (py - launch[1]) * ay < 0.0:
            return True
    return False


@nb.njit(cache=True)
def nearest_within(cu: float, cv: float, bounds: np.ndarray, n: int) -> tuple[float, float]:
    """The point nearest (cu, cv) with e . c <= b for the first ``n`` rows (e_x, e_y, b) of ``bounds``:
    itself, else the nearest of its projections on one bound's line and the lines' crossings that keep
    all of them; where none does (bounds that exclude each other), the projections made one by one."""
    def ok(x: float, y: float) -> bool:
        for k in range(n):
            if bounds[k, 0] * x + bounds[k, 1] * y > bounds[k, 2] + 1e-12:
                return False
        return True
    if ok(cu, cv):
        return cu, cv
    best, bx, by = np.inf, cu, cv
    for k in range(n):
        ex, ey, b = bounds[k, 0], bounds[k, 1], bounds[k, 2]
        t = ex * cu + ey * cv - b
        x, y = cu - t * ex, cv - t * ey
        if t > 0.0 and ok(x, y) and (x - cu) ** 2 + (y - cv) ** 2 < best:
            best, bx, by = (x - cu) ** 2 + (y - cv) ** 2, x, y
        for m in range(k + 1, n):
            det = ex * bounds[m, 1] - ey * bounds[m, 0]
            if abs(det) < 1e-9:
                continue
            x = (b * bounds[m, 1] - ey * bounds[m, 2]) / det
            y = (ex * bounds[m, 2] - b * bounds[m, 0]) / det
            if ok(x, y) and (x - cu) ** 2 + (y - cv) ** 2 < best:
                best, bx, by = (x - cu) ** 2 + (y - cv) ** 2, x, y
    if best < np.inf:
        return bx, by
    for k in range(n):
        t = bounds[k, 0] * cu + bounds[k, 1] * cv - bounds[k, 2]
        if t > 0.0:
            cu, cv = cu - t * bounds[k, 0], cv - t * bounds[k, 1]
    return cu, cv


@nb.njit(cache=True)
def window_step(buf: np.ndarray, ring: int, z: float, head: int, n_ok: int, dt: float,
                slope: bool) -> tuple[int, int, bool, float]:
    """One step of a CURRENT_WINDOW ring at ``buf[ring:]``: store ``z``, and once the window is full,
    return minus its rate over the window (m/s). For D16's ring of range residuals that is a reading of
    the current along the surface's direction (positive toward the surface); D21 keeps a ring per
    coordinate of its wall points and projects the two rates on the wall's normal. Returns (head, valid
    steps, whether a reading, the reading).

    The rate is the least-squares slope over the window's k steps (D26, Round 19; ``slope``), whose
    standard error under independent range noise sigma is sigma sqrt(12 / (k (k^2 - 1))) / dt, 0.0116
    m/s for sigma = 0.03 m and k = 20; the two ends' difference (Rounds 8-18, ``slope`` False) has
    sigma sqrt(2) / ((k - 1) dt), 0.0223 m/s."""
    k_w = CURRENT_WINDOW
    buf[ring + head] = z
    head, n_ok = (head + 1) % k_w, min(n_ok + 1, k_w)
    if n_ok < k_w:
        return head, n_ok, False, 0.0
    if not slope:
        return head, n_ok, True, -(z - buf[ring + head]) / ((k_w - 1) * dt)
    acc = 0.0  # sum of (j - mean j) z_j over the window, oldest (at the new head) first
    for j in range(k_w):
        acc += (j - 0.5 * (k_w - 1)) * buf[ring + (head + j) % k_w]
    return head, n_ok, True, -acc / (dt * k_w * (k_w * k_w - 1) / 12.0)


@nb.njit(cache=True)
def fit_add(cur: np.ndarray, ex: float, ey: float, m: float) -> None:
    """Add a reading ``m`` of the current along (ex, ey) (the gyro's heading frame) to D16's sums in
    ``cur`` (the CURRENT_SLOTS)."""
    cur[C_A11], cur[C_A12], cur[C_A22] = cur[C_A11] + ex * ex, cur[C_A12] + ex * ey, cur[C_A22] + ey * ey
    cur[C_B1], cur[C_B2] = cur[C_B1] + ex * m, cur[C_B2] + ey * m
    cur[C_MM], cur[C_READINGS] = cur[C_MM] + m * m, cur[C_READINGS] + 1.0


@nb.njit(cache=True)
def inner_bearing(hfov: float) -> float:
    """SONAR_INNER for a fan of ``hfov`` (rad): the same margin inside its edge (Round 15)."""
    return SONAR_INNER + 0.5 * (hfov - SONAR_HFOV_SET)


@nb.njit(cache=True)
def current_readings(old: np.ndarray, new: np.ndarray, d_o: float, bearing: float, u: float, v: float,
                     rate: float, dt: float, hfov: float, slope: bool) -> None:
    """D16's readings: the sonar's nearest return is a static surface's nearest point, so its range closes
    at the sonar's ground velocity along the bearing; the part the AUV's own motion through the water
    (D8's model u, v and the gyro's ``rate``) does not explain, over CURRENT_WINDOW steps of the same
    surface, is the current along that bearing, added to the fit's sums in the gyro's heading frame.
    ``old``/``new``: the CURRENT_SLOTS, then the ring of residuals (C_RING on); ``hfov``: the sonar's
    aperture (rad), which places the fan's edge (:func:`inner_bearing`); ``slope``: :func:`window_step`'s."""
    k_w, ring = CURRENT_WINDOW, C_RING
    psi, acc, n_ok, head = old[C_PSI] + rate * dt, old[C_ACC], int(old[C_N]), int(old[C_HEAD])
    for k in (C_A11, C_A12, C_A22, C_B1, C_B2, C_MM, C_READINGS):
        new[k] = old[k]
    cb, sb = math.cos(bearing), math.sin(bearing)
    acc -= (u * cb + (v + SONAR_X * rate) * sb) * dt  # the range change its own motion explains
    z = d_o - acc
    inside = abs(bearing) <= inner_bearing(hfov) and d_o < SONAR_FAR  # a surface's nearest point, not the fan's edge
    jump = abs(z - old[ring + (head - 1) % k_w]) > CURRENT_GATE or abs(bearing - old[C_BEARING]) > CURRENT_TURN
    new[C_BEARING] = bearing
    if not inside or (n_ok > 0 and jump):
        n_ok = 0  # nothing in view, a return at the fan's edge, or a new surface: the window starts again
    if inside:
        head, n_ok, full, m = window_step(new, ring, z, head, n_ok, dt, slope)
        if full:  # a full window of one surface: its residual's rate is the current along e
            fit_add(new, math.cos(psi + bearing), math.sin(psi + bearing), m)
    new[C_PSI], new[C_ACC], new[C_N], new[C_HEAD] = psi, acc, n_ok, head


@nb.njit(cache=True)
def current_fit(new: np.ndarray, prior: float, floor: float, sig: float) -> tuple[float, float]:
    """D16's estimate (m/s, body frame) from the fit's sums in ``new`` (the CURRENT_SLOTS; its readings,
    :func:`current_readings`, and D21's, :func:`wall_update`), stored there too. A current is steady in the
    tank: the least-squares current with ``prior`` readings' weight on none (it decides until the readings
    do), none below ``floor`` (m/s) or (D20, ``sig`` > 0) within ``sig`` standard errors of none, by the
    readings' own scatter."""
    psi, a11, a12, a22, b1, b2 = new[C_PSI], new[C_A11], new[C_A12], new[C_A22], new[C_B1], new[C_B2]
    mm, n_read = new[C_MM], new[C_READINGS]
    p11, p22 = a11 + prior, a22 + prior
    det = p11 * p22 - a12 * a12
    cx, cy = (p22 * b1 - a12 * b2) / det, (p11 * b2 - a12 * b1) / det
    if math.hypot(cx, cy) < floor:  # no more than its own model's errors show in still water: no current
        cx, cy = 0.0, 0.0
    elif sig > 0.0:  # D20: nor a fit that does not stand out of its readings' own scatter
        rss = max(mm - 2.0 * (cx * b1 + cy * b2) + cx * cx * a11 + 2.0 * cx * cy * a12 + cy * cy * a22, 0.0)
        # A gate chosen on the training tanks, not a calibrated level: the variance is counted CURRENT_WINDOW
        # times over, which for range noise alone (its windows' differences telescope) is far stricter.
        var = CURRENT_WINDOW * rss / max(n_read - 2.0, 1.0)
        if cx * cx * p11 + 2.0 * cx * cy * a12 + cy * cy * p22 < sig * sig * var:
            cx, cy = 0.0, 0.0
    new[C_CX], new[C_CY] = turn_point(cx, cy, math.cos(psi), math.sin(psi))  # heading frame -> body
    return new[C_CX], new[C_CY]


@nb.njit(cache=True)
def current_shift(old: np.ndarray, new: np.ndarray, rate: float, dt: float, on: bool) -> tuple[float, float]:
    """D23 (Round 16): the change of D16's estimate over the step (``old``/``new``: the CURRENT_SLOTS) x dt
    (m per step of a point's age), in the frame the step's velocity is in (the body's at the step's end;
    :func:`kernels_core.carry_point` subtracts it before turning the point). A current is steady in the tank
    (the fit's own premise), so a point carried for its age with the estimates before is off by their
    difference from the latest; re-carried by this each step, every dead-reckoned point (D7, D9, D15) has
    moved with the latest estimate all along: exactly so at a steady yaw rate, else within rate x dt of
    the shift. A D9 point refreshed by a return (D19's blend) restarts its age with part of its old place
    in it, which later changes then miss. Zero when not ``on``."""
    if not on:
        return 0.0, 0.0
    o_x, o_y = turn_point(old[C_CX], old[C_CY], math.cos(rate * dt), math.sin(rate * dt))  # into the new frame
    return (new[C_CX] - o_x) * dt, (new[C_CY] - o_y) * dt


@nb.njit(cache=True)
def current_offset(surge: float, sway: float, c_x: float, c_y: float, gain: float, u_scale: float,
                   v_scale: float) -> tuple[float, float]:
    """D20: the (surge, sway) command (normalised) with ``gain`` x the current D16 shows (c_x, c_y, m/s in
    the body frame) taken off, so that an AUV whose thrusters push it through the water (no DVL) moves
    over the ground as commanded: the feed-forward thrust for the water velocity command - current
    (docs/controllers.md, Round 12). Unchanged at gain 0 or with no current shown."""
    if gain <= 0.0 or (c_x == 0.0 and c_y == 0.0):
        return surge, sway
    return surge - gain * c_x / u_scale, sway - gain * c_y / v_scale


#: D21 (Round 13): the flat wall beside the AUV in the fan's three outer sectors of a side. Each sector's
#: nearest return on a wall whose normal lies outside the fan is its edge beam's (the beam nearest the
#: normal), at a bearing the sonar's geometry fixes; the outermost and the third give the wall's line
#: (Round 14: the longest chord, its normal the least noisy), the middle one must lie on it.
WALL_COL: Final[float] = 0.1  # m: the middle return off the chord (sonar range noise 0.03 m, sector minima)
WALL_TURN: Final[float] = 0.3  # rad: the chord's normal (heading frame) jumping more is another surface
WALL_ALPHA: Final[float] = 0.1  # the normal's smoothing per step (a chord's angle is noisy)
#: D21's slots per side (the AUV state's ``wall_*``, left then right): the sonar head's own displacement
#: through the water (x, y, heading frame), the smoothed normal (heading frame), valid steps, ring head;
#: then the rings of CURRENT_WINDOW wall points (x, then y; heading frame, own displacement added):
#: kept as points, not ranges, so that a window is read along one normal, the latest (Round 14).
(W_AX, W_AY, W_PHI, W_N, W_HEAD) = range(5)
W_RING: Final[int] = 5
WALL_SIDE: Final[int] = W_RING + 2 * CURRENT_WINDOW


@nb.njit(cache=True)
def edge_bearing(k: int, outer: bool, n_beams: int, hfov: float, n_sectors: int) -> float:
    """Bearing (rad) of sector ``k``'s beam nearest the fan's edge on its side (``outer``: its highest
    beam for the left sectors, else its lowest), as ``sonar_sectors.sector_of_beam`` assigns beams."""
    m = n_beams - 1  # beam i is in sector min(i K // m, K - 1): the sector's beams are ceil(k m / K) ..
    if outer:
        best = m if k == n_sectors - 1 else ((k + 1) * m + n_sectors - 1) // n_sectors - 1  # .. ceil((k+1) m / K) - 1
    else:
        best = (k * m + n_sectors - 1) // n_sectors
    return -0.5 * hfov + (hfov / m) * best


@nb.njit(cache=True)
def wall_update(old: np.ndarray, new: np.ndarray, cur: np.ndarray, sec: np.ndarray, n_beams: int, hfov: float,
                u: float, v: float, rate: float, dt: float, slope: bool) -> None:
    """D21: readings of the current from a flat wall beside the AUV, added to D16's sums in ``cur`` (the
    CURRENT_SLOTS of this step, its gyro heading already advanced). The wall's normal distance from the
    sonar head closes at the head's ground velocity along the normal, across the heading where D16's
    nearest return sees little: the part its own motion through the water (u, v, ``rate``) does not
    explain, over CURRENT_WINDOW steps of one wall, is the current along the normal. The window keeps the
    wall points (the three returns' centroid, own displacement added, heading frame) and reads their
    displacement along the latest smoothed normal (Round 14), so a normal still settling, or one that
    changed at a restart, does not show as a current.
    ``old``/``new``: 2 x WALL_SIDE slots (left, right); ``sec``: the sectors' nearest returns (m); ``slope``:
    :func:`window_step`'s."""
    k_s, k_w, psi = sec.shape[0], CURRENT_WINDOW, cur[C_PSI]
    c_psi, s_psi = math.cos(psi), math.sin(psi)
    c_mid, s_mid = math.cos(psi - 0.5 * rate * dt), math.sin(psi - 0.5 * rate * dt)
    for side in range(2):
        base, sgn, left = side * WALL_SIDE, 1.0 if side == 0 else -1.0, side == 0
        k0, k1, k2 = (k_s - 1, k_s - 2, k_s - 3) if left else (0, 1, 2)
        b0 = edge_bearing(k0, left, n_beams, hfov, k_s)
        b1, b2 = edge_bearing(k1, left, n_beams, hfov, k_s), edge_bearing(k2, left, n_beams, hfov, k_s)
        x0, y0 = sec[k0] * math.cos(b0), sec[k0] * math.sin(b0)
        x1, y1 = sec[k1] * math.cos(b1), sec[k1] * math.sin(b1)
        x2, y2 = sec[k2] * math.cos(b2), sec[k2] * math.sin(b2)
        far = sec[k0] >= SONAR_FAR or sec[k1] >= SONAR_FAR or sec[k2] >= SONAR_FAR
        tx, ty = x0 - x2, y0 - y2  # the longest chord: its normal is the least noisy
        length = math.hypot(tx, ty)
        ok = not far and length > 1e-6
        nx, ny = (-ty / length, tx / length) if ok else (0.0, 0.0)
        dist = nx * x0 + ny * y0
        if dist < 0.0:  # the normal away from the sonar head
            nx, ny, dist = -nx, -ny, -dist
        phi = math.atan2(ny, nx)
        ok = ok and sgn * phi > abs(b0) and sgn * phi < math.pi - 0.2  # its normal outside the fan, this side
        ok = ok and abs(nx * x1 + ny * y1 - dist) < WALL_COL  # the middle return on the line: flat
        n_ok, head, prev = int(old[base + W_N]), int(old[base + W_HEAD]), old[base + W_PHI]
        ring_x, ring_y = base + W_RING, base + W_RING + k_w
        turn = wrap(phi + psi - prev)
        if ok and n_ok > 0 and abs(turn) > WALL_TURN:
            n_ok = 0  # another surface
        sm = phi + psi if n_ok == 0 else prev + WALL_ALPHA * turn
        # the head's own displacement through the water (D8's model, the gyro's swing), heading frame: turned
        # by the step's mid heading (Round 15; the end heading leaked ~u rate dt / 2 into a turning window)
        dx, dy = turn_point(u * dt, (v + SONAR_X * rate) * dt, c_mid, -s_mid)
        ax, ay = old[base + W_AX] + dx, old[base + W_AY] + dy
        # the wall point at the three returns' centroid with the head's own displacement through the water
        # added: still over a window of one wall if the water is
        qx, qy = turn_point((x0 + x1 + x2) / 3.0, (y0 + y1 + y2) / 3.0, c_psi, -s_psi)
        qx, qy = qx + ax, qy + ay
        cs, ss = math.cos(sm), math.sin(sm)
        last = (head - 1) % k_w
        if ok and n_ok > 0 and abs(cs * (qx - old[ring_x + last]) + ss * (qy - old[ring_y + last])) > CURRENT_GATE:
            n_ok, sm = 0, phi + psi  # a jump along the normal: another surface
            cs, ss = math.cos(sm), math.sin(sm)
        if not ok:
            n_ok = 0
        else:  # the window's displacement along the latest normal: its rate is the current along it
            _, _, _, m_x = window_step(new, ring_x, qx, head, n_ok, dt, slope)
            head, n_ok, full, m_y = window_step(new, ring_y, qy, head, n_ok, dt, slope)
            if full:
                fit_add(cur, cs, ss, cs * m_x + ss * m_y)
        new[base + W_AX], new[base + W_AY], new[base + W_PHI] = ax, ay, sm
        new[base + W_N], new[base + W_HEAD] = n_ok, head


@nb.njit(cache=True)
def room_side(sec: np.ndarray, hfov: float, cap: float) -> float:
    """D22 (Round 15): the side of the fan with more lateral room, +1 left, -1 right, 0 a tie: per side the
    sum over its sectors (``sec``, nearest returns, m) of min(range, ``cap``) x |sin bearing| (the sector's
    centre), the water beside the path the AUV would sway into; a return beyond ``cap`` counts as open."""
    room = 0.0
    k_s = sec.shape[0]
    for k in range(k_s // 2):  # mirrored pairs (right sector k, left k_s - 1 - k): open water both ways ties
        room += (min(sec[k_s - 1 - k], cap) - min(sec[k], cap)) * abs(math.sin(sector_centre(k, k_s, hfov)))
    return 1.0 if room > 0.0 else (-1.0 if room < 0.0 else 0.0)
