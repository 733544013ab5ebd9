"""Surface reachability: can the ASV's hull get from its start to each waypoint at all?

Obstacles that reach the ASV's draft (surface-piercing ones included) are walls to it. A waypoint that such
obstacles and the tank walls cut off from the start (a target behind a wall across the tank, inside a ring
of buoys, past a gap narrower than the hull) can never be reached, so the scenario is meaningless.

The check errs only towards accepting: it grids the floor plan and keeps the cells whose centre is at
least ``radius - h`` from every wall and footprint, ``h`` the half diagonal of a cell, with 8-connected
neighbours. Any path that keeps a disk of ``radius`` clear passes only through such cells (the distance
to the obstacles changes by at most ``h`` within a cell), so "no grid path" means "no path"; the grid can
find a path where none is, never the other way round. With ``radius`` the half beam of the hull (the
disk the hull covers whatever its heading) a refusal is certain.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final

import numpy as np

__all__ = ["first_cut_off"]

_CELL: Final[float] = 0.05  # grid cell (m), as in corridor_exists
_MAX_CELLS_PER_SIDE: Final[int] = 400  # a 100 m tank is gridded at 0.25 m: coarser, still never wrong
_SLACK: Final[float] = 2e-9  # m: the geometric checks accept points up to 1e-9 m inside a bound


def first_cut_off(
    length: float,
    width: float,
    start: tuple[float, float],
    points: Sequence[tuple[float, float]],
    footprints: Sequence[Any],
    radius: float,
) -> int | None:
    """Index of the first point that a disk of ``radius`` cannot reach from ``start``, or None.

    Args:
        length, width: the tank floor plan 0 <= x <= length, 0 <= y <= width (m).
        start, points: (x, y) positions (m); each should keep the disk clear of walls and footprints.
        footprints: obstacles with ``footprint_distance(x, y)`` (signed, works on arrays).
        radius: the disk radius (m).
    """
    if not footprints:
        return None
    from scipy import ndimage  # a declared dependency; imported only when a tank has such obstacles

    nx = min(_MAX_CELLS_PER_SIDE, max(1, math.ceil(length / _CELL)))
    ny = min(_MAX_CELLS_PER_SIDE, max(1, math.ceil(width / _CELL)))
    dx, dy = length / nx, width / ny
    xs, ys = (np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dy
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    clearance = np.minimum(np.minimum(gx, length - gx), np.minimum(gy, width - gy))
    for footprint in footprints:
        clearance = np.minimum(clearance, footprint.footprint_distance(gx, gy))
    free = clearance >= radius - 0.5 * math.hypot(dx, dy) - _SLACK
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))

    def label_at(x: float, y: float) -> int:
        i = min(max(int(x / dx), 0), nx - 1)
        j = min(max(int(y / dy), 0), ny - 1)
        return int(labels[i, j])

    home = label_at(*start)
    if home == 0:  # the start itself is not clear: other checks report that
        return None
    for k, point in enumerate(points):
        there = label_at(*point)
        if there not in (0, home):  # a free cell, in another region than the start
            return k
    return None
