"""The forward imaging sonar's fan as the AUV sees it: the nearest return in each of ``SONAR_SECTORS``
equal bearing sectors, beside the fan's nearest return d_O (docs/model.md M4).

An imaging sonar (Oculus M-series) delivers a whole range-bearing image, not one number; the sectors are
its coarsest summary that still shows an obstacle behind a nearer one (docs/controllers.md, Round 3).
One full scan of the fan (``sensors.cast_sonar_beams``) gives both: the nearest return, bit for bit that
of ``sensors.sonar_nearest``, and the sectors.
"""

from __future__ import annotations

from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.layout import SONAR_SECTORS
from dogwalk_env.sensors import cast_sonar_beams, sonar_fan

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
    ranges = work[2 * n_beams : 3 * n_beams]
    step, b0 = cast_sonar_beams(pose, mount_offset_body, n_beams, hfov, vfov, r_max, obstacles, length, width, fan,
                                work[0:n_beams], work[n_beams : 2 * n_beams], ranges)
    n_sectors = sectors.shape[0]
    for k in range(n_sectors):
        sectors[k] = r_max
    best_r = np.inf
    best_b = 0.0
    # Beam i's sector is sector_of_beam(i, ...), stepped on here without its integer division: sector k
    # ends where i K reaches (k + 1) (n_beams - 1).
    k = n_sectors // 2 if n_beams == 1 else 0
    for i in range(n_beams):
        r = min(max(ranges[i], r_min), r_max)
        if r < best_r:  # the first index on ties, as sensors._sonar_scan
            best_r = r
            best_b = b0 + step * i
        while n_beams > 1 and k < n_sectors - 1 and i * n_sectors >= (k + 1) * (n_beams - 1):
            k += 1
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
