"""Random scenarios: seeded random cluttered tanks that always leave the AUV a corridor to the target, and
random horizontal water currents for them."""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from dogwalk_env.hulls import AUV_HULL
from dogwalk_env.scenarios.corridor import corridor_exists
from dogwalk_env.scenarios.fields import ScenarioError, _describe, _is_sequence
from dogwalk_env.scenarios.limits import MAX_CURRENT, MAX_NAME_CHARS, MAX_OBSTACLES
from dogwalk_env.scenarios.schema import (
    AUV_HALF_HEIGHT,
    ASVStart,
    AUVStart,
    Box,
    Cylinder,
    Obstacle,
    Scenario,
    Tank,
)

__all__ = ["DEFAULT_MAX_CURRENT", "random_current", "random_scenario"]

_DEFAULT_RANDOM_TANK: Final[Tank] = Tank(length=5.0, width=4.0, depth=2.5)  # paper Section VI tank
_RANDOM_AUV_Z: Final[float] = -1.5  # paper Section V: AUV depth held at -1.5 m
_RANDOM_END_MARGIN: Final[float] = 0.6  # start/target distance from the end walls (m), as in the built-ins
_RANDOM_SIDE_MARGIN: Final[float] = 0.9  # waypoint distance from the side walls (m)
_RANDOM_RADIUS: Final[tuple[float, float]] = (0.15, 0.6)  # cylinder radius range (m)
_RANDOM_BOX_SIDE: Final[tuple[float, float]] = (0.3, 1.0)  # box side range (m)
_RANDOM_Z_MAX: Final[tuple[float, float]] = (-1.2, -0.3)  # submerged tops (m): the ASV always passes over
_RANDOM_ALONG: Final[tuple[float, float]] = (0.25, 0.8)  # obstacle position as a fraction of path length
_RANDOM_P_INTERSECT: Final[float] = 0.6  # chance an obstacle is placed across the AUV's straight corridor
_RANDOM_OFFSET_MAX: Final[float] = 1.2  # lateral offset (m) of the other obstacles from the path
_RANDOM_P_TWO_WAYPOINTS: Final[float] = 0.5
_RANDOM_MAX_ATTEMPTS: Final[int] = 200  # whole-scenario resamples before giving up
_RANDOM_MAX_PLACEMENTS: Final[int] = 50  # tries to fit one obstacle inside the tank
_CORRIDOR_MARGIN: Final[float] = 0.1  # m, on top of the AUV footprint radius
#: Default top speed (m/s) of a random current. A test tank's flow generator (or the residual circulation
#: of a towing tank) gives a few cm/s to about 0.1 m/s; 0.1 m/s is 40 % of the ASV's 0.25 m/s and 20 % of
#: the AUV's 0.5 m/s top speed (limits.MAX_CURRENT), so both robots can still make headway against it,
#: while an AUV without a DVL (preset "honest") drifts with it unless its controller corrects.
DEFAULT_MAX_CURRENT: Final[float] = 0.1


def _generator(seed: int | np.random.Generator) -> np.random.Generator:
    """``seed`` itself, or a fresh Generator seeded with it (TypeError for anything else)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        if seed < 0:  # numpy's own message would not say which argument
            raise ValueError(f"seed must be a non-negative int or a numpy Generator, got {int(seed)}")
        return np.random.default_rng(int(seed))
    raise TypeError(f"seed must be a non-negative int or a numpy Generator, got {_describe(seed)}")


def random_current(seed: int | np.random.Generator,
                   max_speed: float = DEFAULT_MAX_CURRENT) -> tuple[float, float, float]:
    """A random horizontal current (m/s, world frame): speed uniform in [0, ``max_speed``], direction
    uniform in [-pi, pi), no vertical component (a flow generator drives the water along the tank floor
    plan). Two draws from ``seed`` (an int or a Generator), speed first.

    Raises:
        TypeError: ``seed`` is neither an int nor a Generator.
        ValueError: ``max_speed`` outside [0, limits.MAX_CURRENT].
    """
    rng = _generator(seed)
    if isinstance(max_speed, bool) or not isinstance(max_speed, (int, float)) or not 0.0 <= max_speed <= MAX_CURRENT:
        raise ValueError(f"max_speed must be a number in [0, {MAX_CURRENT}] m/s, got {max_speed!r}")
    speed = float(rng.uniform(0.0, float(max_speed)))
    heading = float(rng.uniform(-math.pi, math.pi))
    return (speed * math.cos(heading), speed * math.sin(heading), 0.0)


def _point_along(points: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Point at arc length ``s`` on a polyline and the unit direction of its segment there."""
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    for k, seg_len in enumerate(lengths):
        if s <= seg_len or k == len(lengths) - 1:
            t = min(max(s / seg_len, 0.0), 1.0)
            return points[k] + t * seg[k], seg[k] / seg_len
        s -= seg_len
    raise AssertionError("unreachable: the loop returns on its last segment")


def _random_obstacle(rng: np.random.Generator, points: np.ndarray, tank: Tank) -> Obstacle | None:
    """One random obstacle near the path, entirely inside the tank, or None if none fitted."""
    lengths = np.hypot(*np.diff(points, axis=0).T)
    total = float(lengths.sum())
    for _ in range(_RANDOM_MAX_PLACEMENTS):
        is_box = bool(rng.random() < 0.5)
        if is_box:
            size_x, size_y = rng.uniform(*_RANDOM_BOX_SIDE, size=2)
            yaw = float(rng.uniform(-math.pi, math.pi))
            half_extent = 0.5 * math.hypot(size_x, size_y)  # conservative reach across the path
        else:
            radius = float(rng.uniform(*_RANDOM_RADIUS))
            half_extent = radius
        centre, direction = _point_along(points, float(rng.uniform(*_RANDOM_ALONG)) * total)
        normal = np.array([-direction[1], direction[0]])  # left of travel
        if rng.random() < _RANDOM_P_INTERSECT:
            reach = half_extent + 0.5 * AUV_HULL[1]  # footprint overlaps the AUV's straight swept beam
        else:
            reach = _RANDOM_OFFSET_MAX
        x, y = centre + float(rng.uniform(-reach, reach)) * normal
        z_max = float(rng.uniform(*_RANDOM_Z_MAX))
        common = {"x": float(x), "y": float(y), "z_min": -tank.depth, "z_max": z_max}
        obstacle: Obstacle
        try:
            if is_box:
                obstacle = Box(size_x=float(size_x), size_y=float(size_y), yaw=yaw, **common)
            else:
                obstacle = Cylinder(radius=radius, **common)
        except ScenarioError:  # centre outside the tank (x or y < 0): its footprint cannot fit either
            continue
        x_lo, x_hi, y_lo, y_hi = obstacle.extent()
        if x_lo >= 0.0 and y_lo >= 0.0 and x_hi <= tank.length and y_hi <= tank.width:
            return obstacle
    return None


def random_scenario(
    seed: int | np.random.Generator,
    *,
    n_obstacles: int | tuple[int, int] = (1, 3),
    tank: Tank | None = None,
    name: str = "random",
) -> Scenario:
    """A random, feasible single-tank scenario.

    The start is near one end of the tank and the target near the other, joined by a straight or
    two-waypoint surface path. Obstacles (cylinders of radius 0.15-0.6 m and boxes of sides 0.3-1.0 m
    with random yaw) stand on the floor with submerged tops (z_max in [-1.2, -0.3] m) near the path,
    many of them across the AUV's straight-line corridor. A draw is kept only if it validates and
    :func:`corridor_exists` finds a path for the AUV hull plus a 0.1 m margin; otherwise it is redrawn.

    Args:
        seed: an int (``np.random.default_rng(seed)``) or a Generator that is drawn from; the global
            NumPy RNG is never used.
        n_obstacles: an exact count, or an inclusive (low, high) range.
        tank: the tank; default 5 m x 4 m x 2.5 m (paper Section VI).
        name: the scenario name.

    Raises:
        ValueError: bad arguments or a tank too small for the layout.
        RuntimeError: no feasible draw within a bounded number of attempts.
    """
    rng = _generator(seed)
    def whole(v: object) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))

    if whole(n_obstacles):
        low = high = int(n_obstacles)  # type: ignore[arg-type]
    elif _is_sequence(n_obstacles) and len(n_obstacles) == 2 and all(whole(v) for v in n_obstacles):
        low, high = (int(v) for v in n_obstacles)
    else:  # "1" or 2.7 would be read as a count: refuse, not guess
        raise ValueError(f"n_obstacles must be an int or a (low, high) pair of ints, got {n_obstacles!r}")
    if not 0 <= low <= high <= MAX_OBSTACLES:
        raise ValueError(f"n_obstacles must satisfy 0 <= low <= high <= {MAX_OBSTACLES}, got {n_obstacles!r}")
    # Checked here: the draw loop below redraws on any ScenarioError, so a bad name would read as "no
    # feasible scenario".
    if not isinstance(name, str) or not name.strip() or len(name) > MAX_NAME_CHARS:
        raise ValueError(f"name must be a non-empty string of at most {MAX_NAME_CHARS} characters, got {name!r}")
    tank = _DEFAULT_RANDOM_TANK if tank is None else tank
    if not isinstance(tank, Tank):
        raise TypeError(f"tank must be a Tank or None, got {_describe(tank)}")
    if tank.depth < -_RANDOM_AUV_Z + AUV_HALF_HEIGHT:
        raise ValueError(
            f"tank.depth must be >= {-_RANDOM_AUV_Z + AUV_HALF_HEIGHT:.3f} m "
            f"for the AUV at z = {_RANDOM_AUV_Z}"
        )
    if tank.length < 4.0 * _RANDOM_END_MARGIN or tank.width < 2.0 * _RANDOM_SIDE_MARGIN:
        raise ValueError(
            f"tank must be at least {4.0 * _RANDOM_END_MARGIN} m long and "
            f"{2.0 * _RANDOM_SIDE_MARGIN} m wide, "
            f"got {tank.length} x {tank.width}"
        )

    y_lo, y_hi = _RANDOM_SIDE_MARGIN, tank.width - _RANDOM_SIDE_MARGIN
    for _ in range(_RANDOM_MAX_ATTEMPTS):
        x_near, x_far = _RANDOM_END_MARGIN, tank.length - _RANDOM_END_MARGIN
        if rng.random() < 0.5:  # start at either end
            x_near, x_far = x_far, x_near
        start = (x_near, float(rng.uniform(y_lo, y_hi)))
        target = (x_far, float(rng.uniform(y_lo, y_hi)))
        if rng.random() < _RANDOM_P_TWO_WAYPOINTS:
            via_x = 0.5 * (x_near + x_far) + float(rng.uniform(-0.15, 0.15)) * tank.length
            path: tuple[tuple[float, float], ...] = ((via_x, float(rng.uniform(y_lo, y_hi))), target)
        else:
            path = (target,)
        points = np.array([start, *path], dtype=float)
        yaw = math.atan2(path[0][1] - start[1], path[0][0] - start[0])  # face the first waypoint
        count = int(rng.integers(low, high + 1))
        obstacles = [_random_obstacle(rng, points, tank) for _ in range(count)]
        if any(o is None for o in obstacles):
            continue
        try:
            scenario = Scenario(
                name=name,
                description=f"random_scenario: {count} obstacle(s), {len(path)}-waypoint path",
                tank=tank,
                obstacles=tuple(o for o in obstacles if o is not None),
                asv=ASVStart(x=start[0], y=start[1], yaw=yaw),
                auv=AUVStart(x=start[0], y=start[1], z=_RANDOM_AUV_Z, yaw=yaw),
                path=path,
                time_limit=120.0,  # same budget as the paper's single-obstacle cases
            )
        except ScenarioError:
            continue  # e.g. an obstacle on top of a start: redraw
        if corridor_exists(scenario, margin=_CORRIDOR_MARGIN):
            return scenario
    raise RuntimeError(f"random_scenario: no feasible scenario in {_RANDOM_MAX_ATTEMPTS} attempts")
