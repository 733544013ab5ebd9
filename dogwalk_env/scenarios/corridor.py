"""Feasibility: is there a collision-free corridor for the AUV from its start to the target, and how
wide is its narrowest point?"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from scipy import ndimage

from dogwalk_env.scenarios.fields import _real
from dogwalk_env.scenarios.schema import AUV_RADIUS, Obstacle, Scenario, _blocks_auv_band

__all__ = ["corridor_clearance", "corridor_exists"]

_GRID_CELL: Final[float] = 0.05  # occupancy grid cell (m): a quarter of the smallest random obstacle radius


def _grid(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, tuple[int, int], tuple[int, int]]:
    """Cell centres (gx, gy [nx, ny]) of the 0.05 m grid of the tank's floor plan, and the start's and
    the target's cells."""
    length, width = scenario.tank.length, scenario.tank.width
    nx, ny = max(1, math.ceil(length / _GRID_CELL)), max(1, math.ceil(width / _GRID_CELL))
    dx, dy = length / nx, width / ny
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dy, indexing="ij")

    def cell(x: float, y: float) -> tuple[int, int]:
        return min(int(x / dx), nx - 1), min(int(y / dy), ny - 1)

    return gx, gy, cell(scenario.auv.x, scenario.auv.y), cell(*scenario.target)


def _blocking(scenario: Scenario) -> list[Obstacle]:
    """The obstacles that overlap the AUV hull's z-extent at its start depth."""
    return [o for o in scenario.obstacles if _blocks_auv_band(o, scenario.auv.z)]


def _connected(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> bool:
    """Whether ``start`` and ``goal`` are free cells of one 4-connected free region."""
    labels, _ = ndimage.label(free)  # the default structure is 4-connected
    return bool(labels[start] and labels[start] == labels[goal])


def corridor_exists(scenario: Scenario, margin: float = 0.1) -> bool:
    """Whether the AUV hull disk can travel from its start to the target at its start depth.

    On a 0.05 m occupancy grid of the horizontal plane at the AUV depth, a disk of radius
    ``footprint_radius(AUV_HULL) + margin`` must stay clear of the walls and of every obstacle
    overlapping the AUV hull's z-extent; the start and target cells must be free and 4-connected.
    """
    margin = _real(margin, "margin", "m")
    if margin < 0.0:
        raise ValueError(f"margin must be >= 0 m, got {margin!r}")
    clearance = AUV_RADIUS + margin
    length, width = scenario.tank.length, scenario.tank.width
    gx, gy, start, goal = _grid(scenario)
    free = (gx >= clearance) & (gx <= length - clearance) & (gy >= clearance) & (gy <= width - clearance)
    for obstacle in _blocking(scenario):
        free &= obstacle.footprint_distance(gx, gy) > clearance
    return _connected(free, start, goal)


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
    width = scenario.tank.width
    gx, gy, start, goal = _grid(scenario)
    room = np.minimum(gy, width - gy)
    for obstacle in _blocking(scenario):
        room = np.minimum(room, obstacle.footprint_distance(gx, gy))
    room = room - AUV_RADIUS
    lo, hi = 0.0, float(min(room[start], room[goal]))
    if hi <= 0.0 or not _connected(room > lo, start, goal):
        return -math.inf
    while hi - lo > 1e-3:  # invariant: connected at lo, not at hi
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _connected(room > mid, start, goal) else (lo, mid)
    return lo
