"""Scenario components: the tank, the obstacles (cylinders, boxes) and the robots' start poses.

Each is a frozen dataclass validated when it is built (``__post_init__``), on its own: every number is
finite and within the bounds of :mod:`~dogwalk_env.scenarios.limits` that hold whatever the tank
(coordinates inside the largest allowed tank, sizes positive, yaws in [-pi, pi]). What depends on the
tank and on the other parts (an obstacle inside the walls, a start clear of the obstacles) is checked by
:class:`~dogwalk_env.scenarios.schema.Scenario`. Frames: see :mod:`~dogwalk_env.scenarios.schema`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final, Union

import numpy as np

from dogwalk_env.hulls import ASV_DRAFT, ASV_HULL, AUV_HULL, footprint_radius
from dogwalk_env.scenarios.fields import ScenarioError, _angle, _bounded, _set
from dogwalk_env.scenarios.limits import (
    MAX_TANK_DEPTH,
    MAX_TANK_SIDE,
    MIN_TANK_DEPTH,
    MIN_TANK_SIDE,
)

__all__ = [
    "ASVStart",
    "AUVStart",
    "AUV_HALF_HEIGHT",
    "AUV_RADIUS",
    "ASV_HALF_BEAM",
    "ASV_RADIUS",
    "Box",
    "Cylinder",
    "Obstacle",
    "Tank",
]

# Slack (m) for inclusive geometric bounds ("at least r from the wall", "footprint inside the tank") so a
# configuration placed exactly on a bound is not refused because of floating-point rounding.
_GEOM_EPS: Final[float] = 1e-9

# Circumscribed hull radii (m) used as clearances, and the AUV's half height (m) for its z-extent.
ASV_RADIUS: Final[float] = footprint_radius(ASV_HULL)
AUV_RADIUS: Final[float] = footprint_radius(AUV_HULL)
AUV_HALF_HEIGHT: Final[float] = 0.5 * AUV_HULL[2]
# Half the ASV's narrower side (m): the disk it covers whatever its heading, so where this disk cannot
# go the hull cannot go either (the surface reachability check uses it).
ASV_HALF_BEAM: Final[float] = 0.5 * min(ASV_HULL[0], ASV_HULL[1])


_IN_LARGEST = f"inside the largest allowed tank, {MAX_TANK_SIDE} m"
_IN_DEEPEST = f"inside the deepest allowed tank, {MAX_TANK_DEPTH} m"


def _coordinates(obj: object, names: tuple[str, ...]) -> None:
    """Check the named horizontal coordinates (x, y) of ``obj``: within the largest allowed tank (m)."""
    for name in names:
        _set(obj, name, _bounded(getattr(obj, name), name, "m", 0.0, MAX_TANK_SIDE, _IN_LARGEST))


def _depth(value: object, name: str) -> float:
    """A z coordinate (m): at or below the surface z = 0, within the deepest allowed tank."""
    return _bounded(value, name, "m", -MAX_TANK_DEPTH, 0.0, f"at or below the surface, {_IN_DEEPEST}")


def _size(value: object, name: str, hi: float) -> float:
    """A positive horizontal size (m), at most ``hi`` (a side of the largest allowed tank, or half of it)."""
    return _bounded(value, name, "m", 0.0, hi, f"positive, {_IN_LARGEST}", lo_open=True)


@dataclass(frozen=True, kw_only=True)
class Tank:
    """Rectangular tank; the interior is 0 <= x <= length, 0 <= y <= width, -depth <= z <= 0 (m)."""

    length: float
    width: float
    depth: float

    def __post_init__(self) -> None:
        # Reasons for the ranges: dogwalk_env.scenarios.limits.
        for name in ("length", "width"):
            why = "the observation bounds are computed from the tank"
            _set(self, name, _bounded(getattr(self, name), name, "m", MIN_TANK_SIDE, MAX_TANK_SIDE, why))
        why = "room for the AUV's 0.254 m hull below the ASV's draft, at most a deep test tank"
        _set(self, "depth", _bounded(self.depth, "depth", "m", MIN_TANK_DEPTH, MAX_TANK_DEPTH, why))


def _check_z_range(obj: Cylinder | Box) -> None:
    """Shared z-extent check: -MAX_TANK_DEPTH <= z_min < z_max <= 0 (m)."""
    _set(obj, "z_min", _depth(obj.z_min, "z_min"))
    _set(obj, "z_max", _depth(obj.z_max, "z_max"))
    if not obj.z_min < obj.z_max:
        raise ScenarioError("z_min", f"must be < z_max, got z_min={obj.z_min!r}, z_max={obj.z_max!r}")


@dataclass(frozen=True, kw_only=True)
class Cylinder:
    """Vertical cylinder centred at (x, y) occupying z_min <= z <= z_max (m)."""

    x: float
    y: float
    radius: float
    z_min: float
    z_max: float

    def __post_init__(self) -> None:
        _coordinates(self, ("x", "y"))
        _set(self, "radius", _size(self.radius, "radius", 0.5 * MAX_TANK_SIDE))
        _check_z_range(self)

    @property
    def shape(self) -> str:
        """YAML shape tag."""
        return "cylinder"

    def row(self) -> list[float]:
        """Packed row [shape, x, y, hx, hy, z_min, z_max, yaw] (see Scenario.obstacle_array); yaw is unused -> 0."""
        return [0.0, self.x, self.y, self.radius, self.radius, self.z_min, self.z_max, 0.0]

    def footprint_distance(self, x: Any, y: Any) -> Any:
        """Signed horizontal distance (m) from (x, y) to the footprint: < 0 inside. Works on arrays."""
        dx = np.asarray(x, dtype=float) - self.x
        dy = np.asarray(y, dtype=float) - self.y
        return np.hypot(dx, dy) - self.radius

    def extent(self) -> tuple[float, float, float, float]:
        """Footprint bounding box (x_lo, x_hi, y_lo, y_hi) (m)."""
        r = self.radius
        return self.x - r, self.x + r, self.y - r, self.y + r


@dataclass(frozen=True, kw_only=True)
class Box:
    """Box centred at (x, y) with sides size_x, size_y along its own axes, rotated by yaw (rad, CCW)."""

    x: float
    y: float
    size_x: float
    size_y: float
    z_min: float
    z_max: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _coordinates(self, ("x", "y"))
        _set(self, "yaw", _angle(self.yaw, "yaw"))
        _set(self, "size_x", _size(self.size_x, "size_x", MAX_TANK_SIDE))
        _set(self, "size_y", _size(self.size_y, "size_y", MAX_TANK_SIDE))
        _check_z_range(self)

    @property
    def shape(self) -> str:
        """YAML shape tag."""
        return "box"

    def row(self) -> list[float]:
        """Packed row [shape, x, y, hx, hy, z_min, z_max, yaw] with half sizes (see Scenario.obstacle_array)."""
        return [1.0, self.x, self.y, 0.5 * self.size_x, 0.5 * self.size_y, self.z_min, self.z_max, self.yaw]

    def corners(self) -> tuple[tuple[float, float], ...]:
        """World (x, y) of the four footprint corners, counter-clockwise from the (+x, +y) local corner."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = 0.5 * self.size_x, 0.5 * self.size_y
        local = ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))
        return tuple((self.x + c * u - s * v, self.y + s * u + c * v) for u, v in local)

    def footprint_distance(self, x: Any, y: Any) -> Any:
        """Signed horizontal distance (m) from (x, y) to the footprint: < 0 inside. Works on arrays."""
        dx = np.asarray(x, dtype=float) - self.x
        dy = np.asarray(y, dtype=float) - self.y
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        # World offset into the box's own axes (rotate by -yaw), then the usual rectangle SDF.
        qx = np.abs(c * dx + s * dy) - 0.5 * self.size_x
        qy = np.abs(-s * dx + c * dy) - 0.5 * self.size_y
        outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
        inside = np.minimum(np.maximum(qx, qy), 0.0)
        return outside + inside

    def extent(self) -> tuple[float, float, float, float]:
        """Footprint bounding box (x_lo, x_hi, y_lo, y_hi) of the rotated corners (m)."""
        xs, ys = zip(*self.corners())
        return min(xs), max(xs), min(ys), max(ys)


Obstacle = Union[Cylinder, Box]
_SHAPES: Final[dict[str, type[Cylinder] | type[Box]]] = {"cylinder": Cylinder, "box": Box}


@dataclass(frozen=True, kw_only=True)
class ASVStart:
    """ASV start pose on the surface: position (m) and yaw (rad)."""

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _coordinates(self, ("x", "y"))
        _set(self, "yaw", _angle(self.yaw, "yaw"))


@dataclass(frozen=True, kw_only=True)
class AUVStart:
    """AUV start pose: position (m, z < 0 underwater) and yaw (rad); roll and pitch start at 0."""

    x: float
    y: float
    z: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _coordinates(self, ("x", "y"))
        _set(self, "z", _depth(self.z, "z"))
        _set(self, "yaw", _angle(self.yaw, "yaw"))


def _blocks_auv_band(obstacle: Obstacle, z: float) -> bool:
    """Whether the obstacle's z-range overlaps the AUV hull's z-extent when its centre is at depth z."""
    return obstacle.z_min <= z + AUV_HALF_HEIGHT and obstacle.z_max >= z - AUV_HALF_HEIGHT


def _blocks_asv(obstacle: Obstacle) -> bool:
    """Whether the obstacle reaches up into the ASV's draft (ASV hull spans -ASV_DRAFT <= z <= 0)."""
    return obstacle.z_max > -ASV_DRAFT
