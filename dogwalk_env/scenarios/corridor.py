"""Feasibility: is there a collision-free corridor for the AUV from its start to the target, and how
wide is its narrowest point?"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from scipy import ndimage

from dogwalk_env.scenarios.fields import _real
from dogwalk_env.scenarios.schema import AUV_RADIUS, Scenario, _blocks_auv_band

__all__ = ["corridor_clearance", "corridor_exists"]

_GRID_CELL: Final[float] = 0.05  # occupancy grid cell (m): a quarter of the smallest random obstacle radius


def _free_grid(scenario: Scenario, clearance: float) -> tuple[np.ndarray, float, float]:
    """Occupancy grid at the AUV depth: True where a disk of radius ``clearance`` fits.

    Returns (free[nx, ny], cell size along x, cell size along y).
    """
    length, width = scenario.tank.length, scenario.tank.width
    nx, ny = max(1, math.ceil(length / _GRID_CELL)), max(1, math.ceil(width / _GRID_CELL))
    dx, dy = length / nx, width / ny
    xs = (np.arange(nx) + 0.5) * dx
    ys = (np.arange(ny) + 0.5) * dy
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    free = (gx >= clearance) & (gx <= length - clearance) & (gy >= clearance) & (gy <= width - clearance)
    for obstacle in scenario.obstacles:
        if _blocks_auv_band(obstacle, scenario.auv.z):
            free &= obstacle.footprint_distance(gx, gy) > clearance
    return free, dx, dy


def corridor_exists(scenario: Scenario, margin: float = 0.1) -> bool:
    """Whether the AUV hull disk can travel from its start to the target at its start depth.

    Breadth-first search (4-connected, level by level) on a 0.05 m occupancy grid of the horizontal
    plane at the AUV depth, for a disk of radius ``footprint_radius(AUV_HULL) + margin`` that must stay
    clear of the walls and of every obstacle overlapping the AUV hull's z-extent. The start and target
    cells must be free themselves.
    """
    margin = _real(margin, "margin", "m")
    if margin < 0.0:
        raise ValueError(f"margin must be >= 0 m, got {margin!r}")
    free, dx, dy = _free_grid(scenario, AUV_RADIUS + margin)
    nx, ny = free.shape

    def cell(x: float, y: float) -> tuple[int, int]:
        return min(int(x / dx), nx - 1), min(int(y / dy), ny - 1)

    start, goal = cell(scenario.auv.x, scenario.auv.y), cell(*scenario.target)
    if not (free[start] and free[goal]):
        return False
    reached = np.zeros_like(free)
    reached[start] = True
    frontier = reached.copy()
    # Each level adds at least one cell, so the search ends within free.size levels.
    for _ in range(free.size):
        grown = np.zeros_like(frontier)
        grown[1:, :] |= frontier[:-1, :]
        grown[:-1, :] |= frontier[1:, :]
        grown[:, 1:] |= frontier[:, :-1]
        grown[:, :-1] |= frontier[:, 1:]
        frontier = grown & free & ~reached
        if not frontier.any():
            break
        reached |= frontier
        if reached[goal]:
            return True
    return bool(reached[goal])


def corridor_clearance(scenario: Scenario) -> float:
    """The bottleneck of the AUV's widest corridor, side walls and obstacles only: the largest margin
    (m) beyond the hull's circumscribed radius (``AUV_RADIUS``) that a disk keeps all the way from the
    start to the target, to within 1 mm below. It is :func:`corridor_exists`'s threshold with the end
    walls left out (see below).

    A diagnostic of how hard a tank is to pass (docs/controllers.md, "How narrow"): every random tank
    has at least 0.1 m (its feasibility rule), and a value m means the narrowest gap is the disk's
    diameter plus 2 m (at 0.1 m: 20 cm wider than the disk). Computed on the same 0.05 m grid: the distance of each
    cell centre to the nearest side wall or blocking obstacle, then the largest threshold at which the
    start and target cells lie in one 4-connected free region (bisection to 1 mm). The end walls are
    left out: the start and target sit next to them by construction (0.6 m in the random tanks), so
    they would cap every tank's value there. Returns -inf if no corridor exists even at margin 0.
    """
    length, width = scenario.tank.length, scenario.tank.width
    nx, ny = max(1, math.ceil(length / _GRID_CELL)), max(1, math.ceil(width / _GRID_CELL))
    dx, dy = length / nx, width / ny
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dy, indexing="ij")
    room = np.minimum(gy, width - gy)
    for obstacle in scenario.obstacles:
        if _blocks_auv_band(obstacle, scenario.auv.z):
            room = np.minimum(room, obstacle.footprint_distance(gx, gy))
    room = room - AUV_RADIUS
    start = min(int(scenario.auv.x / dx), nx - 1), min(int(scenario.auv.y / dy), ny - 1)
    goal = min(int(scenario.target[0] / dx), nx - 1), min(int(scenario.target[1] / dy), ny - 1)

    def connected(margin: float) -> bool:
        labels, _ = ndimage.label(room > margin)  # the default structure is 4-connected
        return bool(labels[start] and labels[start] == labels[goal])

    lo, hi = 0.0, float(min(room[start], room[goal]))
    if hi <= 0.0 or not connected(lo):
        return -math.inf
    while hi - lo > 1e-3:  # invariant: connected(lo), not connected(hi)
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if connected(mid) else (lo, mid)
    return lo
