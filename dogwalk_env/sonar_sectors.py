"""The forward imaging sonar's fan as the AUV sees it: the nearest return in each of ``SONAR_SECTORS``
equal bearing sectors, beside the fan's nearest return d_O (docs/model.md M4).

An imaging sonar (Oculus M-series) delivers a whole range-bearing image, not one number; the sectors are
its coarsest summary that still shows an obstacle behind a nearer one (docs/controllers.md, Round 3).
One full scan of the fan gives both: the nearest return, bit for bit that of ``sensors.sonar_nearest``
(and so of ``sonar_nearest_fast``), and the sectors.
"""

from __future__ import annotations

from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.geometry import ray_walls_2d
from dogwalk_env.layout import SONAR_SECTORS
from dogwalk_env.sensors import _sonar_hit, _sonar_obstacle_span, _sonar_setup, _sonar_window, sonar_fan

#: Scratch floats per beam of :func:`sonar_scan_into`: the beam's direction (dx, dy) and its range.
SCAN_WORK_PER_BEAM: Final[int] = 3


@nb.njit(cache=True)
def sector_of_beam(i: int, n_beams: int, n_sectors: int) -> int:
    """Sector of beam ``i`` by its bearing: floor(K (b_i + hfov/2) / hfov), the last beam in the last
    sector; a single beam looks ahead, so it lies in the middle sector."""
    if n_beams == 1:
        return n_sectors // 2
    return min(i * n_sectors // (n_beams - 1), n_sectors - 1)


@nb.njit(cache=True)
def sonar_scan_into(
    pose: np.ndarray, mount_offset_body: np.ndarray, n_beams: int, hfov: float, vfov: float, r_min: float,
    r_max: float, obstacles: np.ndarray, length: float, width: float, work: np.ndarray, fan: np.ndarray,
    sectors: np.ndarray,
) -> tuple[float, float]:
    """(range, bearing) of ``sensors.sonar_nearest`` and the nearest return of each sector into ``sectors``
    [K] (clipped to [r_min, r_max]; r_max = nothing seen). ``work``: :data:`SCAN_WORK_PER_BEAM` n_beams
    floats; ``fan``: the beam bearings (``sensors.sonar_fan``). Every beam is cast against the walls
    (a few ns each), the obstacles only for the beams inside their bounding circle's span."""
    dxs = work[0:n_beams]
    dys = work[n_beams : 2 * n_beams]
    ranges = work[2 * n_beams : 3 * n_beams]
    sx, sy, sz, tan_half_v, step, b0 = _sonar_setup(pose, mount_offset_body, n_beams, hfov, vfov, fan, dxs, dys)
    for i in range(n_beams):
        ranges[i] = ray_walls_2d(sx, sy, dxs[i], dys[i], length, width)
    for k in range(obstacles.shape[0]):
        row = obstacles[k]
        n_win, beta, alpha, rx, ry, ck, sk = _sonar_obstacle_span(row, sx, sy, sz, pose[5], r_max, tan_half_v,
                                                                n_beams, np.inf)
        for j in range(n_win):
            i_lo, i_hi = _sonar_window(j, n_win, beta, alpha, b0, step, n_beams)
            for i in range(i_lo, i_hi + 1):
                t = _sonar_hit(row, rx, ry, ck, sk, dxs[i], dys[i], sz, tan_half_v)
                if t < ranges[i]:
                    ranges[i] = t
    n_sectors = sectors.shape[0]
    for k in range(n_sectors):
        sectors[k] = r_max
    best_r = np.inf
    best_b = 0.0
    for i in range(n_beams):
        r = min(max(ranges[i], r_min), r_max)
        if r < best_r:  # the first index on ties, as sensors._sonar_scan
            best_r = r
            best_b = b0 + step * i
        k = sector_of_beam(i, n_beams, n_sectors)
        if r < sectors[k]:
            sectors[k] = r
    if best_r >= r_max:
        best_b = 0.0
    return best_r, best_b


def sonar_sectors(
    pose: np.ndarray, mount_offset_body: np.ndarray, n_beams: int, hfov: float, vfov: float, r_min: float,
    r_max: float, obstacles: np.ndarray, length: float, width: float, n_sectors: int = SONAR_SECTORS,
) -> tuple[float, float, np.ndarray]:
    """(range, bearing, sectors [n_sectors]) of one noiseless scan, for tests and notebooks."""
    if n_beams < 1 or n_sectors < 1:
        raise ValueError(f"sonar_sectors: n_beams and n_sectors must be >= 1, got {n_beams}, {n_sectors}")
    sectors = np.empty(n_sectors)
    r, b = sonar_scan_into(np.asarray(pose, float), np.asarray(mount_offset_body, float), n_beams, hfov, vfov, r_min,
                           r_max, obstacles, length, width, np.empty(SCAN_WORK_PER_BEAM * n_beams),
                           sonar_fan(n_beams, hfov), sectors)
    return r, b, sectors
