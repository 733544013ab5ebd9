"""Scenario schema: the tank, its obstacles, the robots' start poses, the ASV's surface path and the time limit.

A scenario is plain data, validated when it is built (``__post_init__``), whether it comes from a
YAML file, a dict or code. Every refusal is a :class:`ScenarioError` that names the field path
(``obstacles[1].radius``), says what is allowed, and names the source file when there is one.
Nothing is silently fixed: a scenario either describes a possible start or it is refused (the one
exception: a yaw within 1e-6 rad of +-pi, a rounded pi, is stored as +-pi). Every number has a physical
bound (:mod:`~dogwalk_env.scenarios.limits` gives each with its reason): tank 1-100 m long and wide and
0.5-50 m deep, positions inside it, sizes positive and inside it, yaws in [-pi, pi] (not wrapped),
current at most 0.5 m/s, time limit in (0, 3600] s, at most 100 obstacles and 100 waypoints.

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
from typing import Any, Final

import numpy as np

from dogwalk_env.hulls import ASV_DRAFT
from dogwalk_env.scenarios.fields import (
    ScenarioError,
    _bounded,
    _check_keys,
    _describe,
    _is_sequence,
    _real,
    _set,
)
from dogwalk_env.scenarios.limits import (
    MAX_CURRENT,
    MAX_DESCRIPTION_CHARS,
    MAX_NAME_CHARS,
    MAX_OBSTACLES,
    MAX_TIME_LIMIT,
    MAX_WAYPOINTS,
    START_CLEARANCE,
)
from dogwalk_env.scenarios.shapes import (
    _GEOM_EPS,
    _SHAPES,
    ASV_HALF_BEAM,
    ASV_RADIUS,
    AUV_HALF_HEIGHT,
    AUV_RADIUS,
    ASVStart,
    AUVStart,
    Box,
    Cylinder,
    Obstacle,
    Tank,
    _blocks_asv,
    _blocks_auv_band,
)
from dogwalk_env.scenarios.surface import first_cut_off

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

# --------------------------------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------------------------------
_TOP_REQUIRED: Final[tuple[str, ...]] = ("name", "tank", "obstacles", "asv", "auv", "path", "time_limit")
_TOP_OPTIONAL: Final[tuple[str, ...]] = ("description", "current")


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated scenario: tank, obstacles, robot starts, ASV surface path and time limit.

    Attributes:
        name: non-empty identifier, one line of at most 100 characters.
        tank: the tank box.
        obstacles: up to 100 cylinders and boxes, each entirely inside the tank.
        asv: ASV start on the surface (its hull must clear the walls and any obstacle reaching its draft).
        auv: AUV start (its hull must clear the walls, floor, surface and obstacles in its depth band).
        path: 1 to 100 surface waypoints for the ASV's planner (m); the last one is the target. Each keeps
            the ASV's footprint radius from the walls and its half beam from obstacles reaching its draft,
            and none is cut off from the ASV start by such obstacles; the target is not inside an
            obstacle at the AUV's depth. (Whether the AUV finds a way round submerged obstacles is
            :func:`~dogwalk_env.scenarios.corridor.corridor_exists`'s question, not a validity rule: a
            scenario where it cannot is a legitimate test of getting stuck.)
        time_limit: episode length (s), in (0, 3600].
        current: water current (m/s), world frame, speed at most 0.5 m/s.
        description: free text: what the scenario is for (at most 10 000 characters).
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
        if len(self.name) > MAX_NAME_CHARS or not self.name.isprintable():
            raise ScenarioError(
                "name",
                f"must be one line of at most {MAX_NAME_CHARS} printable characters, got {_describe(self.name)}",
            )
        if not isinstance(self.description, str):
            raise ScenarioError("description", f"must be a string, got {_describe(self.description)}")
        if len(self.description) > MAX_DESCRIPTION_CHARS:
            raise ScenarioError(
                "description", f"must be at most {MAX_DESCRIPTION_CHARS} characters, got {len(self.description)}"
            )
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
        _check_count("obstacles", self.obstacles, MAX_OBSTACLES)
        _set(self, "obstacles", tuple(self.obstacles))
        why = "the episode runner's per-step buffers grow with it; the longest built-in is 300 s"
        time_limit = _bounded(self.time_limit, "time_limit", "s", 0.0, MAX_TIME_LIMIT, why, lo_open=True)
        _set(self, "time_limit", time_limit)
        if not _is_sequence(self.current) or len(self.current) != 3:
            raise ScenarioError(
                "current", f"must be a list of 3 numbers [vx, vy, vz] (m/s), got {_describe(self.current)}"
            )
        current = tuple(_real(v, f"current[{k}]", "m/s") for k, v in enumerate(self.current))
        speed = math.hypot(*current)  # no overflow: hypot scales
        if not speed <= MAX_CURRENT:
            raise ScenarioError(
                "current",
                f"speed |{list(current)}| = {speed:.3g} m/s must be <= {MAX_CURRENT} m/s (the AUV's top speed: "
                "against a faster current neither robot makes headway)",
            )
        _set(self, "current", current)
        if not _is_sequence(self.path) or len(self.path) == 0:
            raise ScenarioError(
                "path", f"must be a non-empty list of [x, y] waypoints (m), got {_describe(self.path)}"
            )
        _check_count("path", self.path, MAX_WAYPOINTS)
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
                state = "inside" if gap <= 0.0 else ("touching" if gap >= radius - _GEOM_EPS else "overlapping")
                raise ScenarioError(
                    who,
                    f"{who.upper()} start ({x}, {y}) is {state} obstacles[{i}] ({obstacle.shape}): "
                    f"its distance to the footprint is {gap:.3f} m, it must exceed the hull footprint "
                    f"radius {radius:.3f} m",
                )

    def _check_auv_depth(self) -> None:
        # The floor bound keeps START_CLEARANCE of water under the hull: a hull resting on the floor at its
        # start would settle into it in the first step and end the episode as a floor collision.
        lo, hi = -self.tank.depth + AUV_HALF_HEIGHT + START_CLEARANCE, -AUV_HALF_HEIGHT
        if not lo - _GEOM_EPS <= self.auv.z <= hi + _GEOM_EPS:
            raise ScenarioError(
                "auv.z",
                f"must keep the hull (half height {AUV_HALF_HEIGHT:.3f} m) between floor and surface, "
                f"{START_CLEARANCE} m off the floor: z in [{lo:.3f}, {hi:.3f}], got {self.auv.z!r}",
            )
        # Under the ASV the AUV's top must be below the ASV's hull, or the two touch at the first step.
        under = math.hypot(self.auv.x - self.asv.x, self.auv.y - self.asv.y) < ASV_RADIUS + AUV_RADIUS
        top = self.auv.z + AUV_HALF_HEIGHT
        if under and top > -ASV_DRAFT - START_CLEARANCE + _GEOM_EPS:
            deepest = -ASV_DRAFT - START_CLEARANCE - AUV_HALF_HEIGHT
            raise ScenarioError(
                "auv.z",
                f"the AUV starts under the ASV (their footprints, radii {ASV_RADIUS:.3f} and {AUV_RADIUS:.3f} m, "
                f"overlap) with its top at z = {top:.3f} m, at or above the ASV's draft ({-ASV_DRAFT} m): start it "
                f"at z <= {deepest:.3f}, or away from the ASV, got {self.auv.z!r}",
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
        # Obstacles reaching the ASV's draft are walls to it: its hull (at least the disk of its half beam,
        # whatever the heading) cannot sit on a waypoint inside or against one.
        walls = {j: o for j, o in enumerate(self.obstacles) if _blocks_asv(o)}
        for i, (x, y) in enumerate(self.path):
            for j, obstacle in walls.items():
                gap = float(obstacle.footprint_distance(x, y))
                if gap < ASV_HALF_BEAM - _GEOM_EPS:
                    where = "inside" if gap <= 0.0 else f"{gap:.3f} m from"
                    raise ScenarioError(
                        f"path[{i}]",
                        f"waypoint ({x}, {y}) is {where} obstacles[{j}] "
                        f"({obstacle.shape}, z_max = {obstacle.z_max}), which reaches the ASV's draft: keep "
                        f"waypoints at least the ASV's half beam {ASV_HALF_BEAM:.3f} m from such obstacles",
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
        # A waypoint behind a wall of such obstacles: the ASV can never get there (surface.py: never wrong).
        start = (self.asv.x, self.asv.y)
        k = first_cut_off(length, width, start, self.path, list(walls.values()), ASV_HALF_BEAM)
        if k is not None:
            raise ScenarioError(
                f"path[{k}]",
                f"waypoint {self.path[k]} is cut off from the ASV start {start} by the walls and the obstacles "
                f"reaching the ASV's draft (z_max > -{ASV_DRAFT} m): no passage as wide as the ASV's beam "
                f"({2 * ASV_HALF_BEAM:.2f} m) leads there",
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
        _check_count("obstacles", raw_obstacles, MAX_OBSTACLES)  # before building a million of them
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


def _check_count(where: str, items: Sequence, most: int) -> None:
    """At most ``most`` obstacles or waypoints (dogwalk_env.scenarios.limits: the batched engine pads
    every tank's arrays to the largest count)."""
    if len(items) > most:
        raise ScenarioError(
            where, f"must have at most {most} entries (the batched engine's arrays), got {len(items)}"
        )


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
