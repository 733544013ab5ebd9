"""Feasibility: is there a collision-free corridor for the AUV from its start to the target?"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from dogwalk_env.scenarios.fields import _real
from dogwalk_env.scenarios.schema import AUV_RADIUS, Scenario, _blocks_auv_band

__all__ = ["corridor_exists"]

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
