"""Scenario schema: the tank, its obstacles, the robots' start poses, the ASV's surface path and the time limit.

A scenario is plain data, validated when it is built (``__post_init__``), whether it comes from a
YAML file, a dict or code. Every refusal is a :class:`ScenarioError` that names the field path
(``obstacles[1].radius``), says what is allowed, and names the source file when there is one.
Nothing is silently fixed: a scenario either describes a possible start or it is refused.

Frames (README, "Frames"): world x along the tank length, y across, z up; the surface is z = 0 and the
floor z = -depth, so the interior is 0 <= x <= length, 0 <= y <= width, -depth <= z <= 0. Yaw is
counter-clockwise seen from above, 0 = facing +x; "left" of travel is the +y side.

YAML schema (one file per scenario; the built-ins live next to this module)::

    name: case2
    description: "..."                # optional
    tank: {length: 5.0, width: 4.0, depth: 2.5}
    obstacles:                        # any number, may be []
      - {shape: cylinder, x: 2.5, y: 1.65, radius: 0.55, z_min: -2.5, z_max: -0.6}
      - {shape: box, x: 3.0, y: 1.0, size_x: 0.6, size_y: 0.8, z_min: -2.5, z_max: -0.5, yaw: 0.0}
    asv: {x: 0.6, y: 2.0, yaw: 0.0}
    auv: {x: 0.6, y: 2.0, z: -1.5, yaw: 0.0}
    path: [[4.4, 2.0]]                # ASV surface waypoints; the last one is the target
    time_limit: 120.0                 # s
    current: [0.0, 0.0, 0.0]          # optional, m/s, world frame
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final, Union

import numpy as np

from dogwalk_env.hulls import ASV_DRAFT, ASV_HULL, AUV_HULL, footprint_radius
from dogwalk_env.scenarios.fields import (
    ScenarioError,
    _check_keys,
    _describe,
    _is_sequence,
    _normalise_reals,
    _positive,
    _real,
    _set,
)

__all__ = [
    "ASVStart",
    "AUVStart",
    "AUV_HALF_HEIGHT",
    "AUV_RADIUS",
    "ASV_RADIUS",
    "Box",
    "Cylinder",
    "Obstacle",
    "Scenario",
    "ScenarioError",
    "Tank",
]

# Circumscribed hull radii (m) used as clearances, and the AUV's half height (m) for its z-extent.
ASV_RADIUS: Final[float] = footprint_radius(ASV_HULL)
AUV_RADIUS: Final[float] = footprint_radius(AUV_HULL)
AUV_HALF_HEIGHT: Final[float] = 0.5 * AUV_HULL[2]

# Slack (m) for inclusive geometric bounds ("at least r from the wall", "footprint inside the tank") so a
# configuration placed exactly on a bound is not refused because of floating-point rounding.
_GEOM_EPS: Final[float] = 1e-9


# --------------------------------------------------------------------------------------------------
# Components
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Tank:
    """Rectangular tank; the interior is 0 <= x <= length, 0 <= y <= width, -depth <= z <= 0 (m)."""

    length: float
    width: float
    depth: float

    def __post_init__(self) -> None:
        for name in ("length", "width", "depth"):
            _set(self, name, _positive(getattr(self, name), name, "m"))


def _check_z_range(obj: Cylinder | Box) -> None:
    """Shared z-extent check: z_min < z_max (m)."""
    _normalise_reals(obj, {"z_min": "m", "z_max": "m"})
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
        _normalise_reals(self, {"x": "m", "y": "m"})
        _set(self, "radius", _positive(self.radius, "radius", "m"))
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
        _normalise_reals(self, {"x": "m", "y": "m", "yaw": "rad"})
        _set(self, "size_x", _positive(self.size_x, "size_x", "m"))
        _set(self, "size_y", _positive(self.size_y, "size_y", "m"))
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
        _normalise_reals(self, {"x": "m", "y": "m", "yaw": "rad"})


@dataclass(frozen=True, kw_only=True)
class AUVStart:
    """AUV start pose: position (m, z < 0 underwater) and yaw (rad); roll and pitch start at 0."""

    x: float
    y: float
    z: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _normalise_reals(self, {"x": "m", "y": "m", "z": "m", "yaw": "rad"})


def _blocks_auv_band(obstacle: Obstacle, z: float) -> bool:
    """Whether the obstacle's z-range overlaps the AUV hull's z-extent when its centre is at depth z."""
    return obstacle.z_min <= z + AUV_HALF_HEIGHT and obstacle.z_max >= z - AUV_HALF_HEIGHT


def _blocks_asv(obstacle: Obstacle) -> bool:
    """Whether the obstacle reaches up into the ASV's draft (ASV hull spans -ASV_DRAFT <= z <= 0)."""
    return obstacle.z_max > -ASV_DRAFT


# --------------------------------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------------------------------
_TOP_REQUIRED: Final[tuple[str, ...]] = ("name", "tank", "obstacles", "asv", "auv", "path", "time_limit")
_TOP_OPTIONAL: Final[tuple[str, ...]] = ("description", "current")


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated scenario: tank, obstacles, robot starts, ASV surface path and time limit.

    Attributes:
        name: non-empty identifier.
        tank: the tank box.
        obstacles: any number of cylinders and boxes, each entirely inside the tank.
        asv: ASV start on the surface (its hull must clear the walls and any obstacle reaching its draft).
        auv: AUV start (its hull must clear the walls, floor, surface and obstacles in its depth band).
        path: surface waypoints for the ASV's planner (m); the last one is the target.
        time_limit: episode length (s).
        current: water current (m/s), world frame.
        description: free text: what the scenario is for.
    """

    name: str
    tank: Tank
    obstacles: tuple[Cylinder | Box, ...]
    asv: ASVStart
    auv: AUVStart
    path: tuple[tuple[float, float], ...]
    time_limit: float
    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    description: str = ""

    def __post_init__(self) -> None:
        self._check_types()
        self._check_obstacles()
        self._check_robot("asv", self.asv.x, self.asv.y, ASV_RADIUS, [_blocks_asv(o) for o in self.obstacles])
        self._check_auv_depth()
        auv_band = [_blocks_auv_band(o, self.auv.z) for o in self.obstacles]
        self._check_robot("auv", self.auv.x, self.auv.y, AUV_RADIUS, auv_band)
        self._check_path(auv_band)

    # -- validation steps -------------------------------------------------------------------------
    def _check_types(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ScenarioError("name", f"must be a non-empty string, got {_describe(self.name)}")
        if not isinstance(self.description, str):
            raise ScenarioError("description", f"must be a string, got {_describe(self.description)}")
        for attr, cls in (("tank", Tank), ("asv", ASVStart), ("auv", AUVStart)):
            if not isinstance(getattr(self, attr), cls):
                raise ScenarioError(attr, f"must be a {cls.__name__}, got {_describe(getattr(self, attr))}")
        if not _is_sequence(self.obstacles):
            raise ScenarioError(
                "obstacles", f"must be a list of obstacles (may be empty), got {_describe(self.obstacles)}"
            )
        for i, obstacle in enumerate(self.obstacles):
            if not isinstance(obstacle, (Cylinder, Box)):
                raise ScenarioError(
                    f"obstacles[{i}]", f"must be a Cylinder or a Box, got {_describe(obstacle)}"
                )
        _set(self, "obstacles", tuple(self.obstacles))
        _set(self, "time_limit", _positive(self.time_limit, "time_limit", "s"))
        if not _is_sequence(self.current) or len(self.current) != 3:
            raise ScenarioError(
                "current", f"must be a list of 3 numbers [vx, vy, vz] (m/s), got {_describe(self.current)}"
            )
        _set(self, "current", tuple(_real(v, f"current[{k}]", "m/s") for k, v in enumerate(self.current)))
        if not _is_sequence(self.path) or len(self.path) == 0:
            raise ScenarioError(
                "path", f"must be a non-empty list of [x, y] waypoints (m), got {_describe(self.path)}"
            )
        waypoints = []
        for i, waypoint in enumerate(self.path):
            if not _is_sequence(waypoint) or len(waypoint) != 2:
                raise ScenarioError(f"path[{i}]", f"must be a pair [x, y] (m), got {_describe(waypoint)}")
            waypoints.append(
                (_real(waypoint[0], f"path[{i}][0]", "m"), _real(waypoint[1], f"path[{i}][1]", "m"))
            )
        _set(self, "path", tuple(waypoints))

    def _check_obstacles(self) -> None:
        length, width, depth = self.tank.length, self.tank.width, self.tank.depth
        for i, obstacle in enumerate(self.obstacles):
            x_lo, x_hi, y_lo, y_hi = obstacle.extent()
            inside = (
                x_lo >= -_GEOM_EPS and y_lo >= -_GEOM_EPS
                and x_hi <= length + _GEOM_EPS and y_hi <= width + _GEOM_EPS
            )
            if not inside:
                kind = "rotated corners" if isinstance(obstacle, Box) else "circle"
                raise ScenarioError(
                    f"obstacles[{i}]",
                    f"{obstacle.shape} footprint ({kind}) spans x [{x_lo:.3f}, {x_hi:.3f}], "
                    f"y [{y_lo:.3f}, {y_hi:.3f}]; "
                    f"it must lie entirely inside the tank 0 <= x <= {length}, 0 <= y <= {width}",
                )
            if obstacle.z_min < -depth - _GEOM_EPS:
                raise ScenarioError(
                    f"obstacles[{i}].z_min", f"must be in [-depth, 0] = [{-depth}, 0], got {obstacle.z_min!r}"
                )
            if obstacle.z_max > _GEOM_EPS:
                raise ScenarioError(
                    f"obstacles[{i}].z_max",
                    f"must be in [-depth, 0] = [{-depth}, 0] (0 = surface-piercing), got {obstacle.z_max!r}",
                )

    def _check_robot(self, who: str, x: float, y: float, radius: float, relevant: Sequence[bool]) -> None:
        """Hull disk of ``radius`` at (x, y) inside the walls and clear of the relevant obstacles."""
        for axis, value, size in (("x", x, self.tank.length), ("y", y, self.tank.width)):
            if not radius - _GEOM_EPS <= value <= size - radius + _GEOM_EPS:
                raise ScenarioError(
                    f"{who}.{axis}",
                    f"hull (footprint radius {radius:.3f} m) crosses a wall: {axis} must be in "
                    f"[{radius:.3f}, {size - radius:.3f}], got {value!r}",
                )
        for i, obstacle in enumerate(self.obstacles):
            if not relevant[i]:
                continue
            gap = float(obstacle.footprint_distance(x, y))
            if gap <= radius:
                state = "inside" if gap <= 0.0 else "touching"
                raise ScenarioError(
                    who,
                    f"{who.upper()} start ({x}, {y}) is {state} obstacles[{i}] ({obstacle.shape}): "
                    f"its distance to the footprint is {gap:.3f} m, it must exceed the hull footprint "
                    f"radius {radius:.3f} m",
                )

    def _check_auv_depth(self) -> None:
        lo, hi = -self.tank.depth + AUV_HALF_HEIGHT, -AUV_HALF_HEIGHT
        if not lo - _GEOM_EPS <= self.auv.z <= hi + _GEOM_EPS:
            raise ScenarioError(
                "auv.z",
                f"must keep the hull (half height {AUV_HALF_HEIGHT:.3f} m) between floor and surface: "
                f"z in [{lo:.3f}, {hi:.3f}], got {self.auv.z!r}",
            )

    def _check_path(self, auv_band: Sequence[bool]) -> None:
        length, width = self.tank.length, self.tank.width
        r = ASV_RADIUS
        for i, (x, y) in enumerate(self.path):
            x_ok = r - _GEOM_EPS <= x <= length - r + _GEOM_EPS
            y_ok = r - _GEOM_EPS <= y <= width - r + _GEOM_EPS
            if not (x_ok and y_ok):
                raise ScenarioError(
                    f"path[{i}]",
                    f"waypoint ({x}, {y}) must be at least the ASV footprint radius {r:.3f} m from the "
                    "walls: "
                    f"x in [{r:.3f}, {length - r:.3f}], y in [{r:.3f}, {width - r:.3f}]",
                )
        # The AUV is led to the target at its start depth; a target inside an obstacle can never be reached.
        tx, ty = self.path[-1]
        last = len(self.path) - 1
        for i, obstacle in enumerate(self.obstacles):
            if auv_band[i] and float(obstacle.footprint_distance(tx, ty)) <= 0.0:
                raise ScenarioError(
                    f"path[{last}]",
                    f"target ({tx}, {ty}) at the AUV depth z = {self.auv.z} lies inside obstacles[{i}] "
                    f"({obstacle.shape}); move the target or the obstacle",
                )

    # -- derived quantities -----------------------------------------------------------------------
    @property
    def target(self) -> tuple[float, float]:
        """Final surface waypoint (m)."""
        return self.path[-1]

    def obstacle_array(self) -> np.ndarray:
        """Obstacles packed for the compiled kernels as float64 [n, 8] rows
        [shape, x, y, hx, hy, z_min, z_max, yaw]: shape 0 is a vertical cylinder (hx = hy = radius, yaw 0),
        1 a box (hx, hy its half sizes along its own axes, yaw its rotation CCW about z); (x, y) is the
        centre and the obstacle occupies z_min <= z <= z_max.

        A fresh array each call, so callers may keep or modify it.
        """
        if not self.obstacles:
            return np.zeros((0, 8), dtype=np.float64)
        return np.array([o.row() for o in self.obstacles], dtype=np.float64)

    # -- (de)serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain dict in the YAML schema (floats, lists, str); ``from_dict(to_dict())`` equals ``self``."""
        obstacles = [{"shape": o.shape, **dataclasses.asdict(o)} for o in self.obstacles]
        return {
            "name": self.name,
            "description": self.description,
            "tank": dataclasses.asdict(self.tank),
            "obstacles": obstacles,
            "asv": dataclasses.asdict(self.asv),
            "auv": dataclasses.asdict(self.auv),
            "path": [list(p) for p in self.path],
            "time_limit": self.time_limit,
            "current": list(self.current),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<dict>") -> Scenario:
        """Build and validate a scenario from a mapping in the YAML schema.

        Raises:
            ScenarioError: naming the field path, the allowed values and ``source``.
        """
        try:
            return cls._from_dict(data)
        except ScenarioError as err:
            raise err.from_source(source) from None
        except RecursionError:  # a value nested thousands deep, built in code
            raise ScenarioError("<top level>", "lists or mappings nested too deeply", source) from None

    @classmethod
    def _from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        top = _check_keys(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)
        tank = _build(Tank, top["tank"], "tank", ("length", "width", "depth"))
        raw_obstacles = top["obstacles"]
        if not _is_sequence(raw_obstacles):
            raise ScenarioError(
                "obstacles", f"must be a list of obstacles (use [] for none), got {_describe(raw_obstacles)}"
            )
        obstacles = tuple(_build_obstacle(o, f"obstacles[{i}]") for i, o in enumerate(raw_obstacles))
        asv = _build(ASVStart, top["asv"], "asv", ("x", "y"), ("yaw",))
        auv = _build(AUVStart, top["auv"], "auv", ("x", "y", "z"), ("yaw",))
        optional = {key: top[key] for key in _TOP_OPTIONAL if key in top}
        return cls(
            name=top["name"],
            tank=tank,
            obstacles=obstacles,
            asv=asv,
            auv=auv,
            path=top["path"],
            time_limit=top["time_limit"],
            **optional,
        )

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (``dataclasses.replace``), validated again."""
        allowed = [f.name for f in dataclasses.fields(self)]
        for key in changes:
            if key not in allowed:
                raise ScenarioError(key, f"unknown Scenario field {key!r}; allowed: {', '.join(allowed)}")
        return dataclasses.replace(self, **changes)


def _build(cls: type, data: object, where: str, required: Sequence[str], optional: Sequence[str] = ()) -> Any:
    """Check keys of one YAML mapping and construct ``cls`` from it, nesting error paths under ``where``."""
    mapping = _check_keys(data, where, required, optional)
    try:
        return cls(**dict(mapping))
    except ScenarioError as err:
        raise err.within(where) from None


def _build_obstacle(data: object, where: str) -> Obstacle:
    """One obstacle mapping -> Cylinder | Box, dispatching on its ``shape`` key."""
    if not isinstance(data, Mapping):
        raise ScenarioError(where, f"must be a mapping with a 'shape' key, got {_describe(data)}")
    if "shape" not in data:
        raise ScenarioError(f"{where}.shape", f"missing required key 'shape' (allowed: {', '.join(_SHAPES)})")
    shape = data["shape"]
    if not isinstance(shape, str) or shape not in _SHAPES:
        raise ScenarioError(f"{where}.shape", f"must be one of {', '.join(_SHAPES)}, got {_describe(shape)}")
    cls = _SHAPES[shape]
    names_ = [f.name for f in dataclasses.fields(cls)]
    optional = [f.name for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING]
    required = ["shape", *[n for n in names_ if n not in optional]]
    mapping = _check_keys(data, where, required, optional)
    try:
        return cls(**{k: v for k, v in mapping.items() if k != "shape"})
    except ScenarioError as err:
        raise err.within(where) from None
