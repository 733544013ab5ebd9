"""Scenarios: the tank, its obstacles, the robots' start poses, the ASV's surface path and the time limit.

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

Built-ins (paper Section V, ERRATA "What the paper reports"): ``empty``, ``case1``, ``case2``,
``case3`` and ``obscured_tank``; see :func:`names` and each file's ``description``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Final, Union

import numpy as np
import yaml

from dogwalk_env.hulls import ASV_DRAFT, ASV_HULL, AUV_HULL, footprint_radius

__all__ = [
    "ASVStart",
    "AUVStart",
    "Box",
    "Cylinder",
    "Obstacle",
    "Scenario",
    "ScenarioError",
    "Tank",
    "corridor_exists",
    "from_yaml",
    "load",
    "names",
    "random_scenario",
]

# Built-in scenario names, in the order the paper presents them (Section V).
_BUILTIN_NAMES: Final[tuple[str, ...]] = ("empty", "case1", "case2", "case3", "obscured_tank")
_YAML_SUFFIXES: Final[tuple[str, ...]] = (".yaml", ".yml")

# Circumscribed hull radii (m) used as clearances, and the AUV's half height (m) for its z-extent.
ASV_RADIUS: Final[float] = footprint_radius(ASV_HULL)
AUV_RADIUS: Final[float] = footprint_radius(AUV_HULL)
AUV_HALF_HEIGHT: Final[float] = 0.5 * AUV_HULL[2]

# Slack (m) for inclusive geometric bounds ("at least r from the wall", "footprint inside the tank") so a
# configuration placed exactly on a bound is not refused because of floating-point rounding.
_GEOM_EPS: Final[float] = 1e-9


# --------------------------------------------------------------------------------------------------
# Errors and field checks
# --------------------------------------------------------------------------------------------------
class ScenarioError(ValueError):
    """A scenario field is missing, malformed or describes an impossible start.

    Attributes:
        field: dotted/indexed path of the offending field, e.g. ``"obstacles[1].radius"``.
        detail: what is wrong and what is allowed.
        source: the file (or ``"<dict>"``) the scenario came from, or ``None`` for code.
    """

    def __init__(self, field: str, detail: str = "", source: str | None = None) -> None:
        # Keep every constructor argument in ``args`` so the error pickles (multiprocessing workers).
        super().__init__(field, detail, source)
        self.field = field
        self.detail = detail
        self.source = source

    def __str__(self) -> str:
        where = f"{self.source}: " if self.source else ""
        body = f"{self.field}: {self.detail}" if self.detail else self.field
        return where + body

    def within(self, prefix: str) -> ScenarioError:
        """The same error with its field path nested under ``prefix`` (``"tank"`` -> ``"tank.length"``)."""
        if not prefix:
            return ScenarioError(self.field, self.detail, self.source)
        joined = prefix if not self.field else (
            f"{prefix}{self.field}" if self.field.startswith("[") else f"{prefix}.{self.field}"
        )
        return ScenarioError(joined, self.detail, self.source)

    def from_source(self, source: str | None) -> ScenarioError:
        """The same error, naming the file it came from."""
        return ScenarioError(self.field, self.detail, source)


def _describe(value: object) -> str:
    """Short ``type value`` text for error messages."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def _real(value: object, name: str, unit: str = "") -> float:
    """``value`` as a finite float; bools, strings and other types are refused."""
    unit_txt = f" ({unit})" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                # PyYAML (YAML 1.1) reads "1e-3" as a string; "1.0e-3" is a float.
                hint = "; strings are not numbers (YAML reads 1e-3 as a string: write 1.0e-3)"
            except ValueError:
                pass
        raise ScenarioError(name, f"must be a number{unit_txt}, got {_describe(value)}{hint}")
    out = float(value)
    if not math.isfinite(out):
        raise ScenarioError(name, f"must be a finite number{unit_txt}, got {out!r}")
    return out


def _positive(value: object, name: str, unit: str = "m") -> float:
    """``value`` as a finite float > 0."""
    out = _real(value, name, unit)
    if out <= 0.0:
        raise ScenarioError(name, f"must be > 0 ({unit}), got {out!r}")
    return out


def _check_keys(data: object, where: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping:
    """Refuse a non-mapping, unknown keys or missing required keys; return the mapping."""
    if not isinstance(data, Mapping):
        raise ScenarioError(where or "<top level>", f"must be a mapping, got {_describe(data)}")
    allowed = (*required, *optional)
    prefix = f"{where}." if where else ""
    for key in data:
        if key not in allowed:
            raise ScenarioError(
                f"{prefix}{key}",
                f"unknown key {key!r}; allowed keys are {', '.join(allowed)}",
            )
    for key in required:
        if key not in data:
            raise ScenarioError(
                f"{prefix}{key}",
                f"missing required key {key!r} (required: {', '.join(required)}"
                + (f"; optional: {', '.join(optional)})" if optional else ")"),
            )
    return data


def _is_sequence(value: object) -> bool:
    """A list/tuple/array-like, but not a string, bytes or mapping."""
    return isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes, Mapping))


def _set(obj: object, name: str, value: object) -> None:
    """Store a normalised value on a frozen dataclass from ``__post_init__``."""
    object.__setattr__(obj, name, value)


def _normalise_reals(obj: object, names_units: Mapping[str, str]) -> None:
    """Replace each named field of ``obj`` by its value as a finite float."""
    for name, unit in names_units.items():
        _set(obj, name, _real(getattr(obj, name), name, unit))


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


# --------------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------------
class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys instead of silently keeping the last one."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ScenarioError(str(key), f"duplicate key {key!r} (line {key_node.start_mark.line + 1})")
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _from_text(text: str, source: str) -> Scenario:
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 -- a SafeLoader subclass
    except ScenarioError as err:
        raise err.from_source(source) from None
    except yaml.YAMLError as err:
        raise ScenarioError("<yaml>", f"not valid YAML: {err}", source) from None
    return Scenario.from_dict(data, source=source)


def from_yaml(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario YAML file.

    Raises:
        FileNotFoundError: naming the path when the file does not exist.
        ScenarioError: naming the file and the field when the content is invalid.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(2, "scenario file not found", str(p))
    return _from_text(p.read_text(encoding="utf-8"), str(p))


def names() -> list[str]:
    """Names of the built-in scenarios (paper Section V)."""
    return list(_BUILTIN_NAMES)


@functools.lru_cache(maxsize=None)
def _builtin(name: str) -> Scenario:
    # Scenarios are frozen, so one shared instance per built-in is safe.
    resource = resources.files(__name__).joinpath(f"{name}.yaml")
    return _from_text(resource.read_text(encoding="utf-8"), f"{name}.yaml (built-in)")


def load(name_or_path: str | os.PathLike[str] | Scenario) -> Scenario:
    """A built-in by name, a scenario YAML file by path (.yaml/.yml), or a Scenario passed through.

    Raises:
        ScenarioError: unknown name (the message lists :func:`names`) or invalid content.
        FileNotFoundError: a .yaml/.yml path that does not exist.
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"load() takes a scenario name, a path or a Scenario, got {_describe(name_or_path)}")
    if isinstance(name_or_path, str) and name_or_path in _BUILTIN_NAMES:
        return _builtin(name_or_path)
    path = Path(name_or_path)
    if path.suffix.lower() in _YAML_SUFFIXES:
        return from_yaml(path)
    raise ScenarioError(
        "scenario",
        f"unknown scenario {os.fspath(name_or_path)!r}: give a built-in name ({', '.join(_BUILTIN_NAMES)}) "
        f"or a path to a {'/'.join(_YAML_SUFFIXES)} file",
    )


# --------------------------------------------------------------------------------------------------
# Feasibility: is there a collision-free corridor for the AUV?
# --------------------------------------------------------------------------------------------------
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


# --------------------------------------------------------------------------------------------------
# Random scenarios
# --------------------------------------------------------------------------------------------------
_DEFAULT_RANDOM_TANK: Final[Tank] = Tank(length=5.0, width=4.0, depth=2.5)  # paper Section V tank
_RANDOM_AUV_Z: Final[float] = -1.5  # paper Section IV: AUV depth held at -1.5 m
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
        if is_box:
            obstacle = Box(size_x=float(size_x), size_y=float(size_y), yaw=yaw, **common)
        else:
            obstacle = Cylinder(radius=radius, **common)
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
        tank: the tank; default 5 m x 4 m x 2.5 m (paper Section V).
        name: the scenario name.

    Raises:
        ValueError: bad arguments or a tank too small for the layout.
        RuntimeError: no feasible draw within a bounded number of attempts.
    """
    if isinstance(seed, np.random.Generator):
        rng = seed
    elif isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        rng = np.random.default_rng(int(seed))
    else:
        raise TypeError(f"seed must be an int or a numpy Generator, got {_describe(seed)}")
    if isinstance(n_obstacles, (int, np.integer)) and not isinstance(n_obstacles, bool):
        low = high = int(n_obstacles)
    elif _is_sequence(n_obstacles) and len(n_obstacles) == 2:
        low, high = (int(v) for v in n_obstacles)
    else:
        raise ValueError(f"n_obstacles must be an int or a (low, high) pair, got {n_obstacles!r}")
    if not 0 <= low <= high:
        raise ValueError(f"n_obstacles must satisfy 0 <= low <= high, got {n_obstacles!r}")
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
