"""Tests for dogwalk_env.scenarios: loading, validation, packing, built-in geometry, random generator.

Geometric expectations are computed here from the hull sizes (dogwalk_env.hulls), not read back from
the module under test, so a wrong clearance or side in the module makes these tests fail.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import dogwalk_env
from dogwalk_env import scenarios
from dogwalk_env.hulls import ASV_DRAFT, ASV_HULL, AUV_HULL, footprint_radius
from dogwalk_env.scenarios import random_tanks
from dogwalk_env.scenarios import (
    ASVStart,
    AUVStart,
    Box,
    Cylinder,
    Scenario,
    ScenarioError,
    Tank,
    corridor_clearance,
    corridor_exists,
    from_yaml,
    load,
    names,
    random_current,
    random_scenario,
)

R_AUV = 0.5 * math.hypot(AUV_HULL[0], AUV_HULL[1])  # circumscribed footprint radius (m)
R_ASV = 0.5 * math.hypot(ASV_HULL[0], ASV_HULL[1])
HALF_BEAM_AUV = 0.5 * AUV_HULL[1]  # half of the AUV's straight-line swept width (m)
BUILTINS = ["empty", "case1", "case2", "case3", "obscured_tank"]


def test_hull_radii_match_hulls_module() -> None:
    assert footprint_radius(AUV_HULL) == pytest.approx(R_AUV)
    assert footprint_radius(ASV_HULL) == pytest.approx(R_ASV)


# --------------------------------------------------------------------------------------------------
# Built-ins and loading
# --------------------------------------------------------------------------------------------------
def test_names_lists_builtins_and_their_files() -> None:
    assert names() == BUILTINS
    folder = Path(scenarios.__file__).parent
    assert sorted(p.stem for p in folder.glob("*.yaml")) == sorted(BUILTINS)
    names().append("mutated")  # a fresh list each call
    assert names() == BUILTINS


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_loads_validates_and_documents(name: str) -> None:
    scenario = load(name)
    assert isinstance(scenario, Scenario)
    assert scenario.name == name
    assert len(scenario.description) > 40  # intent documented
    text = (Path(scenarios.__file__).parent / f"{name}.yaml").read_text()
    assert text.lstrip().startswith("#")  # and commented in the file
    assert load(scenario) is scenario  # Scenario passes through
    assert corridor_exists(scenario)
    # Re-validating the same data from a dict gives an equal object.
    assert Scenario.from_dict(scenario.to_dict()) == scenario


@pytest.mark.parametrize("name", BUILTINS)
def test_yaml_round_trip(name: str) -> None:
    scenario = load(name)
    text = yaml.safe_dump(scenario.to_dict(), sort_keys=False)
    assert Scenario.from_dict(yaml.safe_load(text)) == scenario


def test_round_trip_with_box_current_and_multi_waypoints(tmp_path: Path) -> None:
    scenario = load("case2").replace(
        obstacles=(Box(x=3.0, y=1.0, size_x=0.6, size_y=0.8, z_min=-2.5, z_max=-0.5, yaw=0.3),),
        path=((2.5, 2.5), (4.4, 2.0)),
        current=(0.05, -0.02, 0.0),
    )
    path = tmp_path / "mine.yml"
    path.write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    assert load(path) == scenario
    assert load(str(path)) == scenario
    assert from_yaml(path) == scenario


def test_load_user_yaml_file(tmp_path: Path) -> None:
    path = tmp_path / "user.yaml"
    path.write_text(
        """
name: mine
tank: {length: 6.0, width: 3.0, depth: 2.0}
obstacles:
  - {shape: box, x: 3.0, y: 1.0, size_x: 0.6, size_y: 0.8, z_min: -2.0, z_max: -0.5, yaw: 0.5}
  - {shape: cylinder, x: 4.5, y: 2.0, radius: 0.3, z_min: -2.0, z_max: 0.0}
asv: {x: 0.6, y: 1.5}
auv: {x: 0.6, y: 1.5, z: -1.0}
path: [[3.0, 2.4], [5.5, 1.0]]
time_limit: 60
"""
    )
    scenario = load(path)
    assert scenario.name == "mine"
    assert scenario.tank == Tank(length=6.0, width=3.0, depth=2.0)
    assert [o.shape for o in scenario.obstacles] == ["box", "cylinder"]
    assert scenario.asv == ASVStart(x=0.6, y=1.5, yaw=0.0)
    assert scenario.auv.yaw == 0.0
    assert scenario.target == (5.5, 1.0)
    assert scenario.time_limit == 60.0 and isinstance(scenario.time_limit, float)
    assert scenario.current == (0.0, 0.0, 0.0)
    assert scenario.description == ""


def test_missing_file_names_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        load(missing)
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        from_yaml(str(missing))


def test_unknown_name_lists_builtins() -> None:
    with pytest.raises(ScenarioError) as info:
        load("case4")
    for name in BUILTINS:
        assert name in str(info.value)


def test_file_errors_name_the_source(tmp_path: Path) -> None:
    data = load("case2").to_dict()
    data["tank"]["depth"] = -1.0
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match="tank.depth") as info:
        load(path)
    assert "broken.yaml" in str(info.value)
    assert info.value.field == "tank.depth"


def test_yaml_duplicate_key_and_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "dup.yaml"
    path.write_text(yaml.safe_dump(load("case1").to_dict()) + "time_limit: 5.0\n")
    with pytest.raises(ScenarioError, match="duplicate key 'time_limit'"):
        load(path)
    path.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="dup.yaml"):
        load(path)


# --------------------------------------------------------------------------------------------------
# Refusals: each mutation of a valid dict must be refused with the field named
# --------------------------------------------------------------------------------------------------
def _set_obstacle(**fields: Any) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        d["obstacles"][0].update(fields)

    return mutate


def _del(*keys: Any) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        target = d
        for k in keys[:-1]:
            target = target[k]
        del target[keys[-1]]

    return mutate


def _put(value: Any, *keys: Any) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        target = d
        for k in keys[:-1]:
            target = target[k]
        target[keys[-1]] = value

    return mutate


def _move_robots(x: float, y: float) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        d["asv"].update(x=x, y=y)
        d["auv"].update(x=x, y=y)

    return mutate


def _put_auv_xy(x: float, y: float) -> Callable[[dict], None]:
    return lambda d: d["auv"].update(x=x, y=y)


def _append_obstacle(obstacle: dict) -> Callable[[dict], None]:
    return lambda d: d["obstacles"].append(obstacle)


_BOX = {
    "shape": "box", "x": 3.5, "y": 3.0, "size_x": 0.4, "size_y": 0.4, "z_min": -2.5, "z_max": -0.5, "yaw": 0.0,
}

# (id, mutation of case2's dict, text the message must contain). case2: cylinder (2.5, 1.65) r 0.55,
# z [-2.5, -0.6], robots at (0.6, 2.0), AUV z -1.5, path [[4.4, 2.0]].
REFUSALS: list[tuple[str, Callable[[dict], None], str]] = [
    ("unknown top key", _put(1, "colour"), "colour"),
    ("unknown tank key", _put(1.0, "tank", "height"), "tank.height"),
    ("unknown obstacle key", _set_obstacle(yaw=0.2), "obstacles[0].yaw"),  # cylinders have no yaw
    ("unknown asv key", _put(0.0, "asv", "z"), "asv.z"),
    ("missing top key", _del("time_limit"), "time_limit"),
    ("missing tank key", _del("tank", "depth"), "tank.depth"),
    ("missing auv z", _del("auv", "z"), "auv.z"),
    ("missing obstacle radius", _del("obstacles", 0, "radius"), "obstacles[0].radius"),
    ("missing shape", _del("obstacles", 0, "shape"), "obstacles[0].shape"),
    ("bad shape", _set_obstacle(shape="sphere"), "obstacles[0].shape"),
    ("bool is not a number", _put(True, "tank", "length"), "tank.length"),
    ("string is not a number", _set_obstacle(radius="0.5"), "obstacles[0].radius"),
    ("yaml exponent string", _put("1e2", "time_limit"), "time_limit"),
    ("nan", _put(float("nan"), "asv", "x"), "asv.x"),
    ("inf", _put(float("inf"), "time_limit"), "time_limit"),
    ("negative radius", _set_obstacle(radius=-0.2), "obstacles[0].radius"),
    ("zero tank width", _put(0.0, "tank", "width"), "tank.width"),
    ("negative tank depth", _put(-2.5, "tank", "depth"), "tank.depth"),
    ("zero box side", _append_obstacle({**_BOX, "size_x": 0.0}), "obstacles[1].size_x"),
    ("box string yaw", _append_obstacle({**_BOX, "yaw": "north"}), "obstacles[1].yaw"),
    ("cylinder crosses wall", _set_obstacle(x=4.7), "obstacles[0]"),
    ("cylinder crosses y=0", _set_obstacle(y=0.4), "obstacles[0]"),
    # Unrotated this box spans x [4.55, 4.75]; rotated by 45 deg its corners reach x = 5.004 > 5.
    ("rotated box corner outside", _append_obstacle({**_BOX, "x": 4.65, "size_x": 0.2, "size_y": 0.8,
                                                     "yaw": math.pi / 4}), "obstacles[1]"),
    ("z_min above z_max", _set_obstacle(z_min=-0.5, z_max=-0.6), "obstacles[0].z_min"),
    ("z_min equal z_max", _set_obstacle(z_min=-0.6, z_max=-0.6), "obstacles[0].z_min"),
    ("z_min below floor", _set_obstacle(z_min=-2.6), "obstacles[0].z_min"),
    ("z_max above surface", _set_obstacle(z_max=0.1), "obstacles[0].z_max"),
    ("obstacles not a list", _put({"shape": "cylinder"}, "obstacles"), "obstacles"),
    ("obstacles null", _put(None, "obstacles"), "obstacles"),
    ("obstacle not a mapping", _put([1, 2], "obstacles", 0), "obstacles[0]"),
    ("tank not a mapping", _put([5, 4, 2.5], "tank"), "tank"),
    ("asv crosses wall x", _put(0.3, "asv", "x"), "asv.x"),
    ("asv crosses wall y", _put(3.7, "asv", "y"), "asv.y"),
    ("auv crosses wall y", _put(0.3, "auv", "y"), "auv.y"),
    ("auv crosses far wall x", _put(4.7, "auv", "x"), "auv.x"),
    ("auv too deep", _put(-2.4, "auv", "z"), "auv.z"),  # floor at -2.5, half height 0.127
    ("auv too shallow", _put(-0.1, "auv", "z"), "auv.z"),
    ("auv above surface", _put(0.5, "auv", "z"), "auv.z"),
    ("auv inside obstacle", _put(2.5, "auv", "x"), "auv"),
    # Centre (2.5, 1.65) r 0.55: the AUV 0.55 + 0.9 R_AUV from the centre touches with its hull.
    ("auv hull touches obstacle", _put_auv_xy(2.5 - 0.55 - 0.9 * R_AUV, 1.65), "auv"),
    ("both on obstacle", _move_robots(2.5, 1.65), "auv"),
    # A surface buoy (z [-0.3, 0]) next to the start: only the ASV is in its z-range.
    ("asv touches surface obstacle", _append_obstacle({"shape": "cylinder", "x": 1.2, "y": 2.0, "radius": 0.3,
                                                       "z_min": -0.3, "z_max": 0.0}), "asv"),
    ("path empty", _put([], "path"), "path"),
    ("path not a list", _put("4.4, 2.0", "path"), "path"),
    ("waypoint triple", _put([[4.4, 2.0, 0.0]], "path"), "path[0]"),
    ("waypoint string", _put(["4.4, 2.0"], "path"), "path[0]"),
    ("waypoint string coord", _put([[4.4, "2.0"]], "path"), "path[0][1]"),
    ("waypoint near wall", _put([[4.8, 2.0]], "path"), "path[0]"),
    ("second waypoint outside", _put([[3.0, 2.0], [4.4, -1.0]], "path"), "path[1]"),
    ("target inside obstacle", _put([[2.5, 1.65]], "path"), "path[0]"),
    ("time_limit zero", _put(0.0, "time_limit"), "time_limit"),
    ("time_limit negative", _put(-5.0, "time_limit"), "time_limit"),
    ("current length", _put([0.1, 0.0], "current"), "current"),
    ("current nan", _put([0.0, float("nan"), 0.0], "current"), "current[1]"),
    ("current bool", _put([0.0, 0.0, False], "current"), "current[2]"),
    ("name empty", _put("", "name"), "name"),
    ("name not str", _put(3, "name"), "name"),
    ("description not str", _put(["x"], "description"), "description"),
]


@pytest.mark.parametrize(("mutate", "needle"), [r[1:] for r in REFUSALS], ids=[r[0] for r in REFUSALS])
def test_refusals_name_the_field(mutate: Callable[[dict], None], needle: str) -> None:
    data = copy.deepcopy(load("case2").to_dict())
    mutate(data)
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(data, source="case2-mutated")
    message = str(info.value)
    assert needle in message
    assert "case2-mutated" in message
    assert isinstance(info.value, ValueError)


ACCEPTED: list[tuple[str, Callable[[dict], None]]] = [
    ("surface-piercing z_max = 0 away from the ASV", _set_obstacle(z_max=0.0)),
    ("obstacle touching the floor and a wall", _set_obstacle(y=0.55)),
    ("waypoint over a submerged obstacle", _put([[2.5, 1.65], [4.4, 2.0]], "path")),
    ("submerged top just below the ASV draft", _append_obstacle(
        {"shape": "cylinder", "x": 1.2, "y": 2.0, "radius": 0.3, "z_min": -0.3, "z_max": -0.11})),
    ("rotated box that fits", _append_obstacle({**_BOX, "x": 4.65, "size_x": 0.2, "size_y": 0.8})),
    ("robots at the exact wall clearance", _move_robots(max(R_AUV, R_ASV), 2.0)),
    ("AUV at its deepest", _put(-2.5 + 0.5 * AUV_HULL[2] + 0.01, "auv", "z")),  # 0.01 m off the floor
    ("empty obstacles", _put([], "obstacles")),
    ("integers accepted", _put(120, "time_limit")),
]


@pytest.mark.parametrize("mutate", [a[1] for a in ACCEPTED], ids=[a[0] for a in ACCEPTED])
def test_valid_edge_cases_are_accepted(mutate: Callable[[dict], None]) -> None:
    data = copy.deepcopy(load("case2").to_dict())
    mutate(data)
    Scenario.from_dict(data)


def test_code_built_objects_are_validated() -> None:
    with pytest.raises(ScenarioError, match="radius"):
        Cylinder(x=1.0, y=1.0, radius=0.0, z_min=-1.0, z_max=0.0)
    with pytest.raises(ScenarioError, match="size_y"):
        Box(x=1.0, y=1.0, size_x=0.5, size_y=-0.5, z_min=-1.0, z_max=0.0)
    with pytest.raises(ScenarioError, match="length"):
        Tank(length=True, width=4.0, depth=2.5)  # type: ignore[arg-type]
    base = load("case1")
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]"):
        base.replace(obstacles=(Cylinder(x=0.1, y=2.0, radius=0.5, z_min=-2.5, z_max=-0.9),))
    with pytest.raises(ScenarioError, match="time_limit"):
        base.replace(time_limit=-1.0)
    with pytest.raises(ScenarioError, match="colour"):
        base.replace(colour="red")
    with pytest.raises(ScenarioError, match="auv.z"):
        base.replace(auv=AUVStart(x=0.6, y=2.0, z=-3.0))
    with pytest.raises(ScenarioError, match=r"obstacles\[0\]"):
        base.replace(obstacles=("cylinder",))
    # Lists in code are normalised to tuples of floats.
    changed = base.replace(path=[[4, 2]], obstacles=[])
    assert changed.path == ((4.0, 2.0),) and changed.obstacles == ()
    assert base.time_limit == 120.0  # the original is untouched


def test_error_pickles() -> None:
    import pickle

    err = ScenarioError("tank.length", "must be > 0", "x.yaml")
    back = pickle.loads(pickle.dumps(err))
    assert str(back) == str(err) == "x.yaml: tank.length: must be > 0"


# --------------------------------------------------------------------------------------------------
# Packing and footprint geometry
# --------------------------------------------------------------------------------------------------
def test_obstacle_array_layout() -> None:
    yaw = 0.7
    scenario = load("case1").replace(
        obstacles=(
            Cylinder(x=2.5, y=1.75, radius=0.2, z_min=-2.5, z_max=-0.9),
            Box(x=3.5, y=3.0, size_x=0.6, size_y=0.4, z_min=-2.0, z_max=-0.5, yaw=yaw),
        )
    )
    arr = scenario.obstacle_array()
    assert arr.dtype == np.float64 and arr.shape == (2, 8)
    np.testing.assert_array_equal(arr[0], [0.0, 2.5, 1.75, 0.2, 0.2, -2.5, -0.9, 0.0])
    np.testing.assert_array_equal(arr[1], [1.0, 3.5, 3.0, 0.3, 0.2, -2.0, -0.5, yaw])
    arr[:] = 0.0  # a fresh array each call
    assert scenario.obstacle_array()[0, 1] == 2.5
    empty = load("empty").obstacle_array()
    assert empty.shape == (0, 8) and empty.dtype == np.float64
    assert scenario.obstacles[0].shape == "cylinder" and scenario.obstacles[1].shape == "box"


def test_box_corners_and_distance() -> None:
    box = Box(x=1.0, y=2.0, size_x=0.6, size_y=0.2, z_min=-1.0, z_max=0.0, yaw=math.pi / 2)
    # Rotated 90 deg CCW: its own x axis points along world +y, so it spans x [0.9, 1.1], y [1.7, 2.3].
    corners = np.array(box.corners())
    np.testing.assert_allclose(np.sort(corners[:, 0]), [0.9, 0.9, 1.1, 1.1], atol=1e-12)
    np.testing.assert_allclose(np.sort(corners[:, 1]), [1.7, 1.7, 2.3, 2.3], atol=1e-12)
    assert box.footprint_distance(1.5, 2.0) == pytest.approx(0.4)
    assert box.footprint_distance(1.0, 2.5) == pytest.approx(0.2)
    assert box.footprint_distance(1.4, 2.7) == pytest.approx(0.5)  # diagonal from corner (1.1, 2.3)
    assert box.footprint_distance(1.0, 2.0) == pytest.approx(-0.1)
    # An asymmetric yaw catches a rotation applied the wrong way round.
    yaw = math.pi / 6
    tilted = Box(x=2.0, y=1.0, size_x=0.8, size_y=0.4, z_min=-1.0, z_max=0.0, yaw=yaw)
    along, across = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    centre = np.array([2.0, 1.0])
    np.testing.assert_allclose(tilted.corners()[0], centre + 0.4 * along + 0.2 * across, atol=1e-12)
    assert tilted.footprint_distance(*(centre + 0.7 * along)) == pytest.approx(0.3)
    assert tilted.footprint_distance(*(centre + 0.5 * across)) == pytest.approx(0.3)
    assert tilted.footprint_distance(*(centre + 0.35 * along)) == pytest.approx(-0.05)
    cyl = Cylinder(x=1.0, y=1.0, radius=0.5, z_min=-1.0, z_max=0.0)
    assert cyl.footprint_distance(4.0, 5.0) == pytest.approx(4.5)


# --------------------------------------------------------------------------------------------------
# Built-in geometry (paper Section VI)
# --------------------------------------------------------------------------------------------------
def _single(name: str) -> tuple[Scenario, Cylinder, float]:
    scenario = load(name)
    assert len(scenario.obstacles) == 1
    (cyl,) = scenario.obstacles
    assert isinstance(cyl, Cylinder)
    return scenario, cyl, scenario.auv.y


@pytest.mark.parametrize("name", ["empty", "case1", "case2", "case3"])
def test_single_obstacle_layout(name: str) -> None:
    s = load(name)
    assert s.tank == Tank(length=5.0, width=4.0, depth=2.5)
    assert s.auv.z == -1.5
    assert (s.asv.x, s.asv.y) == (s.auv.x, s.auv.y)  # ASV directly above the AUV
    assert s.asv.yaw == s.auv.yaw == 0.0 and s.auv.x == pytest.approx(0.6)
    assert s.path == ((4.4, s.auv.y),)
    assert s.time_limit == 120.0
    for obstacle in s.obstacles:
        assert obstacle.z_max < -ASV_DRAFT  # submerged: the ASV passes over


def _corridor_overlap(cyl: Cylinder, y0: float) -> float:
    """How far (m) the cylinder reaches into the AUV's straight swept beam |y - y0| <= half beam."""
    return HALF_BEAM_AUV - (abs(cyl.y - y0) - cyl.radius)


@pytest.mark.parametrize("name", ["case1", "case2"])
def test_case1_case2_obstacle_right_and_in_corridor(name: str) -> None:
    s, cyl, y0 = _single(name)
    assert cyl.y < y0  # right of travel (+x)
    assert _corridor_overlap(cyl, y0) > 0.0
    assert cyl.z_min <= s.auv.z - 0.5 * AUV_HULL[2] and cyl.z_max >= s.auv.z + 0.5 * AUV_HULL[2]
    left_shift = cyl.y + cyl.radius + R_AUV - y0
    right_shift = y0 - (cyl.y - cyl.radius - R_AUV)
    assert 0.0 < left_shift < right_shift  # avoiding left (lambda = 1) is the shorter way
    # The left pass keeps the AUV hull well off the left wall.
    assert s.tank.width - (cyl.y + cyl.radius + 2 * R_AUV) > 0.5


def test_case_sizes_small_vs_large() -> None:
    r1 = _single("case1")[1].radius
    r2 = _single("case2")[1].radius
    r3 = _single("case3")[1].radius
    assert r1 <= 0.25 and r2 >= 0.5 and r3 >= 0.5
    # Case 1's left detour is short compared with Case 2's.
    _, c1, y1 = _single("case1")
    _, c2, y2 = _single("case2")
    assert c1.y + c1.radius + R_AUV - y1 < 0.5 * (c2.y + c2.radius + R_AUV - y2) + 0.1


def test_case3_obstacle_left_near_wall() -> None:
    s, cyl, y0 = _single("case3")
    assert cyl.y > y0  # left of travel (+x)
    assert _corridor_overlap(cyl, y0) > 0.0
    left_pass_y = cyl.y + cyl.radius + R_AUV  # AUV centre needed to pass on the left
    assert s.tank.width - left_pass_y < 0.4  # within ~0.35 m of the left wall
    assert s.tank.width - left_pass_y < min(R_AUV, R_ASV)  # the hull would scrape the wall
    right_pass_y = cyl.y - cyl.radius - R_AUV
    assert right_pass_y - R_AUV > 1.0  # roomy on the right


def _project(points: np.ndarray, x: float, y: float) -> tuple[float, int, float]:
    """(arc length of the nearest point, segment index, signed lateral offset: + = left of travel)."""
    best: tuple[float, float, int, float] | None = None
    s0 = 0.0
    for k in range(len(points) - 1):
        a, b = points[k], points[k + 1]
        d = b - a
        length = float(np.hypot(*d))
        u = d / length
        t = float(np.clip(np.dot([x, y] - a, u), 0.0, length))
        foot = a + t * u
        dist = float(np.hypot(*([x, y] - foot)))
        lateral = float(u[0] * (y - a[1]) - u[1] * (x - a[0]))  # 2D cross product
        if best is None or dist < best[0]:
            best = (dist, s0 + t, k, lateral)
        s0 += length
    assert best is not None
    return best[1], best[2], best[3]


def _room(tank: Tank, x: float, y: float, direction: np.ndarray) -> float:
    """Distance from (x, y) along ``direction`` (unit) to the tank wall."""
    ts = []
    for pos, d, size in ((x, direction[0], tank.length), (y, direction[1], tank.width)):
        if d > 1e-12:
            ts.append((size - pos) / d)
        elif d < -1e-12:
            ts.append(-pos / d)
    return min(ts)


def test_obscured_tank_layout() -> None:
    s = load("obscured_tank")
    assert s.tank == Tank(length=12.0, width=6.0, depth=2.5)
    assert s.time_limit == 300.0 and len(s.path) >= 2 and len(s.obstacles) == 4
    assert (s.asv.x, s.asv.y) == (s.auv.x, s.auv.y) and s.auv.z == -1.5
    points = np.array([(s.auv.x, s.auv.y), *s.path])
    first = points[1] - points[0]
    assert s.auv.yaw == pytest.approx(math.atan2(first[1], first[0]))
    for x, y in points:  # the path keeps >= 0.9 m from the walls
        assert min(x, s.tank.length - x, y, s.tank.width - y) >= 0.9 - 1e-9
    a, b, c, d = s.obstacles
    arcs, sides = [], []
    for obstacle in s.obstacles:
        assert isinstance(obstacle, Cylinder) and obstacle.z_max < -ASV_DRAFT
        arc, _, lateral = _project(points, obstacle.x, obstacle.y)
        arcs.append(arc)
        sides.append(lateral)
        assert HALF_BEAM_AUV - (abs(lateral) - obstacle.radius) > 0.0  # in the AUV's straight corridor
    assert all(later - earlier >= 2.5 for earlier, later in zip(arcs, arcs[1:]))  # order A..D, separated
    assert a.radius < b.radius and c.radius < d.radius and max(a.radius, c.radius) <= 0.25
    assert sides[1] > 0.0  # B left of travel (paper)
    assert sides[3] < 0.0  # D right of travel (paper)
    assert sides[0] < 0.0 and sides[2] > 0.0  # design choice: A right (like Case 1), C left (mirrored)
    # B like Case 3 (the pass on its own side, left, hugs a wall) and D like Case 2 (the pass on the far
    # side from it, left, is roomy; its own side, right, is near a wall too, see obscured_tank.yaml).
    for obstacle, own_side in ((b, 1.0), (d, -1.0)):
        _, seg, _ = _project(points, obstacle.x, obstacle.y)
        u = (points[seg + 1] - points[seg]) / np.hypot(*(points[seg + 1] - points[seg]))
        towards = own_side * np.array([-u[1], u[0]])  # from the path towards the obstacle's side
        gap_own = _room(s.tank, obstacle.x, obstacle.y, towards) - obstacle.radius
        gap_other = _room(s.tank, obstacle.x, obstacle.y, -towards) - obstacle.radius
        assert gap_own - R_AUV < 0.4  # the AUV would pass within ~0.35 m of the wall
        assert gap_other - 2 * R_AUV > 1.0  # the other way round is roomy
    assert corridor_exists(s)


# --------------------------------------------------------------------------------------------------
# Feasibility and the random generator
# --------------------------------------------------------------------------------------------------
def _blocked(obstacles: tuple[Cylinder | Box, ...]) -> Scenario:
    return load("empty").replace(obstacles=obstacles)


def test_corridor_blocked_wall_to_wall() -> None:
    wall = Box(x=2.5, y=2.0, size_x=0.4, size_y=4.0, z_min=-2.5, z_max=-0.3)
    scenario = Scenario(
        name="blocked",
        tank=Tank(length=5.0, width=4.0, depth=2.5),
        obstacles=(wall,),
        asv=ASVStart(x=0.6, y=2.0),
        auv=AUVStart(x=0.6, y=2.0, z=-1.5),
        path=((4.4, 2.0),),
        time_limit=120.0,
    )
    assert not corridor_exists(scenario)
    assert not corridor_exists(scenario, margin=0.0)
    # The same wall below the AUV's z-extent does not block it.
    low = Box(x=2.5, y=2.0, size_x=0.4, size_y=4.0, z_min=-2.5, z_max=-1.5 - 0.5 * AUV_HULL[2] - 0.01)
    assert corridor_exists(scenario.replace(obstacles=(low,)))


@pytest.mark.parametrize(
    ("gap", "margin", "expected"),
    [
        (2 * (R_AUV + 0.1) - 0.1, 0.1, False),  # gap narrower than the inflated hull disk
        (2 * (R_AUV + 0.1) + 0.15, 0.1, True),
        (2 * R_AUV + 0.15, 0.0, True),
        (2 * R_AUV + 0.15, 0.1, False),  # the margin closes it
    ],
)
def test_corridor_gap_between_obstacles(gap: float, margin: float, expected: bool) -> None:
    # Two boxes standing on the side walls leave a gap of width ``gap`` centred on y = 2.0.
    h = 0.5 * (4.0 - gap)
    obstacles = (
        Box(x=2.5, y=0.5 * h, size_x=0.4, size_y=h, z_min=-2.5, z_max=-0.3),
        Box(x=2.5, y=4.0 - 0.5 * h, size_x=0.4, size_y=h, z_min=-2.5, z_max=-0.3),
    )
    assert corridor_exists(_blocked(obstacles), margin=margin) is expected


@pytest.mark.parametrize("gap", [2 * R_AUV + 0.25, 2 * R_AUV + 0.6, 2 * R_AUV + 1.0])
def test_corridor_clearance_is_the_gap_beyond_the_hull_disk(gap: float) -> None:
    # The same two boxes: the widest disk through a gap of width g has radius g / 2, so the margin
    # beyond the AUV's disk is g / 2 - R_AUV, to within the 0.05 m grid (cell centres).
    h = 0.5 * (4.0 - gap)
    obstacles = (
        Box(x=2.5, y=0.5 * h, size_x=0.4, size_y=h, z_min=-2.5, z_max=-0.3),
        Box(x=2.5, y=4.0 - 0.5 * h, size_x=0.4, size_y=h, z_min=-2.5, z_max=-0.3),
    )
    clearance = corridor_clearance(_blocked(obstacles))
    assert clearance == pytest.approx(0.5 * gap - R_AUV, abs=0.03)
    # It is corridor_exists's own threshold where the gap, not the end wall 0.6 m behind the start
    # (which corridor_clearance leaves out), is the narrowest point.
    if clearance + 0.03 < 0.6 - R_AUV:
        assert corridor_exists(_blocked(obstacles), margin=clearance - 0.03)
        assert not corridor_exists(_blocked(obstacles), margin=clearance + 0.03)


def test_corridor_clearance_blocked_and_open() -> None:
    wall = Box(x=2.5, y=2.0, size_x=0.4, size_y=4.0, z_min=-2.5, z_max=-0.3)
    assert corridor_clearance(_blocked((wall,))) == -math.inf
    # An empty 4 m tank: the side walls bound it at 2 m from the centreline.
    assert corridor_clearance(load("empty")) == pytest.approx(2.0 - R_AUV, abs=0.03)
    # Every random tank keeps the generator's 0.1 m margin (its feasibility rule).
    assert all(corridor_clearance(random_scenario(seed)) >= 0.1 - 0.03 for seed in range(10))


def test_random_same_seed_same_scenario() -> None:
    assert random_scenario(7) == random_scenario(7)
    assert random_scenario(np.random.default_rng(7)) == random_scenario(7)
    distinct = {random_scenario(seed) for seed in range(10)}
    assert len(distinct) == 10


def test_random_leaves_global_rng_alone() -> None:
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    random_scenario(3)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


def test_random_feasible_over_50_seeds() -> None:
    crossing = 0
    for seed in range(50):  # bounded loop: 50 seeds
        s = random_scenario(seed)
        assert s.tank == Tank(length=5.0, width=4.0, depth=2.5) and s.name == "random"
        assert 1 <= len(s.obstacles) <= 3 and 1 <= len(s.path) <= 2
        assert corridor_exists(s, margin=0.1)
        assert (s.asv.x, s.asv.y) == (s.auv.x, s.auv.y)
        # Start near one end, target near the other.
        assert min(s.auv.x, s.tank.length - s.auv.x) <= 1.0
        assert abs(s.target[0] - s.auv.x) >= s.tank.length - 2.0
        points = np.array([(s.auv.x, s.auv.y), *s.path])
        hit = False
        for o in s.obstacles:
            assert o.z_min == -s.tank.depth and -1.2 <= o.z_max <= -0.3
            if isinstance(o, Cylinder):
                assert 0.15 <= o.radius <= 0.6
            else:
                assert 0.3 <= o.size_x <= 1.0 and 0.3 <= o.size_y <= 1.0
            _, _, lateral = _project(points, o.x, o.y)
            hit |= abs(lateral) < HALF_BEAM_AUV  # centre inside the straight corridor
            for k in range(len(points) - 1):  # footprint crossing the swept beam of some segment
                a, b = points[k], points[k + 1]
                ts = np.linspace(0.0, 1.0, 200)
                xs, ys = a[0] + ts * (b[0] - a[0]), a[1] + ts * (b[1] - a[1])
                hit |= bool(np.any(o.footprint_distance(xs, ys) < HALF_BEAM_AUV))
        crossing += hit
    assert crossing >= 20  # many scenarios need avoidance


def test_random_options() -> None:
    assert len(random_scenario(1, n_obstacles=2).obstacles) == 2
    assert random_scenario(1, n_obstacles=0).obstacles == ()
    big = Tank(length=8.0, width=5.0, depth=3.0)
    s = random_scenario(2, tank=big, name="big", n_obstacles=(3, 3))
    assert s.tank == big and s.name == "big" and len(s.obstacles) == 3
    assert all(o.z_min == -3.0 for o in s.obstacles)
    with pytest.raises(ValueError):
        random_scenario(1, n_obstacles=(3, 1))
    with pytest.raises(ValueError):
        random_scenario(1, tank=Tank(length=5.0, width=4.0, depth=1.0))
    with pytest.raises(TypeError):
        random_scenario(1.5)  # type: ignore[arg-type]


def test_random_current_is_horizontal_bounded_and_seeded() -> None:
    draws = [random_current(seed, 0.1) for seed in range(50)]
    assert all(vz == 0.0 and math.hypot(vx, vy) <= 0.1 for vx, vy, vz in draws)
    assert len(set(draws)) == 50 and max(math.hypot(vx, vy) for vx, vy, _ in draws) > 0.08
    assert random_current(np.random.default_rng(3), 0.1) == random_current(3, 0.1)
    assert math.hypot(*random_current(3, 0.0)) == 0.0  # a top speed of 0 is still water
    assert random_current(3) == random_current(3, random_tanks.DEFAULT_MAX_CURRENT)
    Scenario.from_dict({**random_scenario(3).to_dict(), "current": list(random_current(3, 0.5))})  # a valid current
    for bad in (-0.1, 0.6, float("nan"), True):
        with pytest.raises(ValueError, match="max_speed"):
            random_current(3, bad)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        random_current(1.5)  # type: ignore[arg-type]
    for draw in (random_current, random_scenario):  # numpy's own message would not name the seed
        with pytest.raises(ValueError, match=r"^seed must be a non-negative int or a numpy Generator, got -1$"):
            draw(-1)


def test_random_gives_up_with_runtime_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(random_tanks, "corridor_exists", lambda *args, **kwargs: False)
    with pytest.raises(RuntimeError, match="attempts"):
        random_scenario(0)


# --------------------------------------------------------------------------------------------------
# Malformed files (issue 14 item 6): every failure is a one-line ScenarioError naming the file
# --------------------------------------------------------------------------------------------------
def _case2_text() -> str:
    """case2 as YAML with flow-style leaves: ``tank: {length: 5.0, ...}``, ``path: [[4.4, 2.0]]``."""
    return yaml.safe_dump(load("case2").to_dict(), sort_keys=False, default_flow_style=None)


def _with_line(key: str, value: str) -> Callable[[], bytes]:
    """case2 as YAML text with the top-level line ``key: ...`` replaced by ``key: value``."""

    def make() -> bytes:
        lines = [f"{key}: {value}" if line.startswith(f"{key}:") else line for line in _case2_text().splitlines()]
        return ("\n".join(lines) + "\n").encode("utf-8")

    return make


def _nested(depth: int) -> str:
    return "[" * depth + "]" * depth


_BIG = "9" * 400  # a 400-digit integer: float() of it overflows

# (id, file bytes, texts the one-line message must contain besides the file name)
MALFORMED: list[tuple[str, Callable[[], bytes], tuple[str, ...]]] = [
    ("unhashable key", lambda: (_case2_text() + "? [a, b]\n: 1\n").encode(), ("key", "line")),
    ("unhashable nested key", lambda: _case2_text().replace("tank: {", "tank: {? {a: 1} : 2, ").encode(),
     ("key", "line")),
    ("400-digit time_limit", _with_line("time_limit", _BIG), ("time_limit",)),
    ("400-digit tank length", lambda: _case2_text().replace("length: 5.0", f"length: {_BIG}").encode(),
     ("tank.length",)),
    ("400-digit radius", lambda: _case2_text().replace("radius: 0.55", f"radius: -{_BIG}").encode(),
     ("obstacles[0].radius",)),
    ("400-digit current", _with_line("current", f"[{_BIG}, 0, 0]"), ("current[0]",)),
    ("400-digit waypoint", lambda: _case2_text().replace("- [4.4, 2.0]", f"- [{_BIG}, 2.0]").encode(),
     ("path[0][0]",)),
    # Python refuses to read integers over 4300 digits: YAML construction fails, so the line is named.
    ("5000-digit integer", _with_line("time_limit", "9" * 5000), ("5000-character int", "line")),
    ("1000-deep nesting", _with_line("description", _nested(1000)), ("nest",)),
    ("100000-deep nesting", _with_line("description", _nested(100_000)), ("nest",)),
    ("non-UTF-8 byte", lambda: _case2_text().encode().replace(b"name: case2", b"name: case\xff2"),
     ("UTF-8", "line")),
    ("UTF-16 file", lambda: _case2_text().encode("utf-16"), ("UTF-8",)),
    ("impossible date", _with_line("time_limit", "2001-13-45"), ("2001-13-45", "line", "month")),
    ("NUL character", lambda: _case2_text().replace("name: case2", "name: a\0b").encode(), ("YAML",)),
    ("syntax error", lambda: b"name: [unclosed\n", ("YAML", "line")),
    ("tab indentation", lambda: b"name: x\ntank:\n\tlength: 5\n", ("YAML",)),
    ("unknown tag", lambda: _case2_text().replace("name: case2", "name: !!python/object:os.system x").encode(),
     ("YAML",)),
    ("binary name", lambda: _case2_text().replace("name: case2", "name: !!binary '@@@'").encode(), ("name",)),
    ("key with a line break", lambda: (_case2_text() + '"bad\\nkey": 1\n').encode(), ("unknown key",)),
    ("huge implicit key", lambda: (_case2_text() + "k" * 100_000 + ": 1\n").encode(), ("YAML",)),
    ("huge explicit key", lambda: (_case2_text() + "? " + "k" * 100_000 + "\n: 1\n").encode(), ("unknown key",)),
    ("self-referencing value", lambda: _case2_text().replace("name: case2", "name: &s [*s]").encode(), ("name",)),
    # Nine levels of nine aliases: 9**9 leaves if anything walked or printed the value in full.
    ("alias bomb", lambda: _case2_text().replace(
        "name: case2", "name: [&a0 [x,x,x,x,x,x,x,x,x], " + ", ".join(
            f"&a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)) + "]").encode(), ("name",)),
    ("empty file", lambda: b"", ("<top level>",)),
    ("a bare list", lambda: b"[1, 2, 3]\n", ("<top level>",)),
    ("file over 1 MiB", lambda: (_case2_text() + "#" * (1 << 20) + "\n").encode(), ("MiB",)),
]


@pytest.mark.parametrize(("make", "needles"), [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_malformed_file_is_a_one_line_scenario_error(tmp_path: Path, make: Callable[[], bytes],
                                                     needles: tuple[str, ...]) -> None:
    path = tmp_path / "bad-input.yaml"
    path.write_bytes(make())
    # No time limit (these machines are shared): a loader that walked or printed the alias bomb in full
    # (9**9 leaves) would hang here, and the message's length bound below catches one that printed it.
    with pytest.raises(ScenarioError) as info:
        load(path)
    message = str(info.value)
    assert len(message.splitlines()) == 1, message
    assert len(message) < 600, message
    assert str(path) in message and info.value.source == str(path)
    for needle in needles:
        assert needle in message, (needle, message)


@pytest.mark.parametrize("value", [10**400, -(10**400), 10**5000], ids=["1e400", "-1e400", "1e5000"])
def test_huge_integers_from_code_are_scenario_errors(value: int) -> None:
    data = load("case2").to_dict()
    data["time_limit"] = value
    with pytest.raises(ScenarioError, match="time_limit") as info:
        Scenario.from_dict(data)
    assert len(str(info.value)) < 600
    with pytest.raises(ScenarioError, match="radius"):
        Cylinder(x=1.0, y=1.0, radius=value, z_min=-1.0, z_max=0.0)


def test_yaml_syntax_error_keeps_its_detail_on_one_line(tmp_path: Path) -> None:
    path = tmp_path / "syntax.yaml"
    path.write_text("name: x\npath: [[1.0, 2.0]\ntank: {}\n")
    with pytest.raises(ScenarioError) as info:
        load(path)
    message = str(info.value)
    assert len(message.splitlines()) == 1
    # PyYAML's own wording (problem, where, context) is kept, with 1-based line numbers.
    assert "while parsing a flow sequence" in message and "line 2" in message, message


# --------------------------------------------------------------------------------------------------
# Physical bounds (issue 14 item 6): every number has one, and the message says it
# --------------------------------------------------------------------------------------------------
def _many_obstacles(n: int) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        d["obstacles"] = [{"shape": "cylinder", "x": 0.1 + 0.04 * (k % 120), "y": 0.1, "radius": 0.02,
                           "z_min": -2.5, "z_max": -2.0} for k in range(n)]

    return mutate


# (id, mutation of case2's dict, texts the message must contain)
OUT_OF_BOUNDS: list[tuple[str, Callable[[dict], None], tuple[str, ...]]] = [
    ("current 27 m/s", _put([27.0, 0.0, 0.0], "current"), ("current", "0.5 m/s")),
    ("current 0.4 + 0.4", _put([0.4, 0.4, 0.0], "current"), ("current", "0.5 m/s")),
    ("vertical current", _put([0.0, 0.0, -0.6], "current"), ("current", "0.5 m/s")),
    ("current 1e308 x 3", _put([1e308, 1e308, 1e308], "current"), ("current",)),
    ("asv yaw 1e20", _put(1e20, "asv", "yaw"), ("asv.yaw", "[-pi, pi]")),
    ("auv yaw -4", _put(-4.0, "auv", "yaw"), ("auv.yaw", "[-pi, pi]")),
    ("box yaw 2 pi", _append_obstacle({**_BOX, "yaw": 2 * math.pi}), ("obstacles[1].yaw", "[-pi, pi]")),
    ("tank 1e40 m", _put(1e40, "tank", "length"), ("tank.length", "100")),
    ("tank 101 m wide", _put(101.0, "tank", "width"), ("tank.width", "100")),
    ("tank 0.9 m long", _put(0.9, "tank", "length"), ("tank.length", "[1.0, 100.0]")),
    ("tank 51 m deep", _put(51.0, "tank", "depth"), ("tank.depth", "[0.5, 50.0]")),
    ("tank 0.4 m deep", _put(0.4, "tank", "depth"), ("tank.depth", "[0.5, 50.0]")),
    ("400-digit tank depth", _put(10**400, "tank", "depth"), ("tank.depth",)),
    ("time_limit 1e12 s", _put(1e12, "time_limit"), ("time_limit", "3600")),
    ("time_limit 3600.5 s", _put(3600.5, "time_limit"), ("time_limit", "3600")),
    ("obstacle x 1e30", _set_obstacle(x=1e30), ("obstacles[0].x",)),
    ("obstacle y -1", _set_obstacle(y=-1.0), ("obstacles[0].y",)),
    ("radius 1e300", _set_obstacle(radius=1e300), ("obstacles[0].radius",)),
    ("z_min -1e300", _set_obstacle(z_min=-1e300), ("obstacles[0].z_min",)),
    ("box side 1e300", _append_obstacle({**_BOX, "size_x": 1e300}), ("obstacles[1].size_x",)),
    ("box side 1e-300 wide but 1e300 long", _append_obstacle({**_BOX, "size_x": 1e-300, "size_y": 1e300}),
     ("obstacles[1].size_y",)),
    ("asv x 1e300", _put(1e300, "asv", "x"), ("asv.x",)),
    ("auv z -1e300", _put(-1e300, "auv", "z"), ("auv.z",)),
    ("waypoint 1e300", _put([[1e300, 2.0]], "path"), ("path[0]",)),
    ("101 obstacles", _many_obstacles(101), ("obstacles", "100")),
    ("101 waypoints", _put([[4.4, 2.0]] * 101, "path"), ("path", "100")),
    ("name 101 characters", _put("n" * 101, "name"), ("name", "100")),
    ("name with a line break", _put("case\n2", "name"), ("name",)),
    ("description 10001 characters", _put("d" * 10_001, "description"), ("description", "10000")),
]


@pytest.mark.parametrize(("mutate", "needles"), [r[1:] for r in OUT_OF_BOUNDS], ids=[r[0] for r in OUT_OF_BOUNDS])
def test_out_of_bounds_values_are_refused(mutate: Callable[[dict], None], needles: tuple[str, ...]) -> None:
    data = copy.deepcopy(load("case2").to_dict())
    mutate(data)
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(data, source="case2-mutated")
    message = str(info.value)
    assert len(message.splitlines()) == 1 and "case2-mutated" in message
    for needle in needles:
        assert needle in message, (needle, message)


def _big_tank(d: dict) -> None:
    d["tank"] = {"length": 100.0, "width": 100.0, "depth": 50.0}
    d["path"] = [[99.5, 99.5]]


def _small_tank(d: dict) -> None:
    d.update(tank={"length": 1.0, "width": 1.0, "depth": 0.5}, obstacles=[], path=[[0.5, 0.5]])
    d["asv"].update(x=0.5, y=0.5)
    d["auv"].update(x=0.5, y=0.5, z=-0.25)


WITHIN_BOUNDS: list[tuple[str, Callable[[dict], None]]] = [
    ("current of exactly 0.5 m/s", _put([0.3, -0.4, 0.0], "current")),
    ("yaws at +-pi", lambda d: (d["asv"].update(yaw=math.pi), d["auv"].update(yaw=-math.pi))),
    ("box yaw pi", _append_obstacle({**_BOX, "yaw": math.pi})),
    ("the largest tank", _big_tank),
    ("the smallest tank", _small_tank),
    ("time_limit 3600 s", _put(3600, "time_limit")),
    ("100 obstacles", _many_obstacles(100)),
    ("100 waypoints", _put([[4.4, 2.0]] * 100, "path")),
    ("name of 100 characters", _put("n" * 100, "name")),
]


@pytest.mark.parametrize("mutate", [a[1] for a in WITHIN_BOUNDS], ids=[a[0] for a in WITHIN_BOUNDS])
def test_values_on_their_bounds_are_accepted(mutate: Callable[[dict], None]) -> None:
    data = copy.deepcopy(load("case2").to_dict())
    mutate(data)
    scenario = Scenario.from_dict(data)
    assert Scenario.from_dict(scenario.to_dict()) == scenario


def test_rounded_pi_yaw_is_clamped() -> None:
    # 3.14159265359 is pi rounded to 11 decimals, 2e-13 above math.pi: kept, as exactly pi.
    assert ASVStart(x=1.0, y=1.0, yaw=3.14159265359).yaw == math.pi
    assert Box(x=1.0, y=1.0, size_x=0.5, size_y=0.5, z_min=-1.0, z_max=0.0, yaw=-3.14159265359).yaw == -math.pi
    with pytest.raises(ScenarioError, match=r"yaw.*\[-pi, pi\]"):
        ASVStart(x=1.0, y=1.0, yaw=3.1416)


def test_replace_checks_the_bounds_too() -> None:
    base = load("case1")
    assert base.replace(time_limit=3600.0).time_limit == 3600.0
    assert base.replace(time_limit=25.5).time_limit == 25.5
    with pytest.raises(ScenarioError, match="time_limit"):
        base.replace(time_limit=1e9)
    with pytest.raises(ScenarioError, match="current"):
        base.replace(current=(0.0, 1.0, 0.0))
    with pytest.raises(ScenarioError, match="obstacles"):
        base.replace(obstacles=base.obstacles * 101)
    with pytest.raises(ScenarioError, match=r"length: must be in \[1.0, 100.0\] m"):
        Tank(length=1e40, width=4.0, depth=2.5)


# --------------------------------------------------------------------------------------------------
# The stricter checks change nothing that was valid: built-ins and random tanks, bit for bit
# --------------------------------------------------------------------------------------------------
#: sha256 of the reprs, recorded before the bounds and meaning checks of issue 14 item 6 were added
#: (built-ins: without their descriptions, which are prose whose paper citations were corrected since;
#: the same digest as the code before issue 10).
BUILTIN_FINGERPRINT = "2938d70f8ef4620f77b240ebcf9342f5eb20ddf5f2b4123da9a5cffc0f310378"
RANDOM_FINGERPRINT = "d965e871d08e6480b55284908cb7e71f6fb9356f17f7f42acf9c80fd38afbd0f"


def test_builtins_unchanged_and_revalidate() -> None:
    digest = hashlib.sha256()
    for name in BUILTINS:
        scenario = load(name)
        digest.update(repr(dataclasses.replace(scenario, description="")).encode())
        assert Scenario.from_dict(scenario.to_dict()) == scenario
        assert scenario.replace() == scenario
    assert digest.hexdigest() == BUILTIN_FINGERPRINT


@pytest.mark.slow
def test_500_random_tanks_per_family_unchanged_and_revalidate() -> None:
    digest = hashlib.sha256()
    for family in ((1, 1), (1, 3), (0, 10)):  # the obstacle-count families the project uses
        for seed in range(500):  # bounded: 1500 tanks, a few seconds
            scenario = random_scenario(seed, n_obstacles=family)
            digest.update(repr(scenario).encode())
            assert Scenario.from_dict(scenario.to_dict()) == scenario
    assert digest.hexdigest() == RANDOM_FINGERPRINT


# --------------------------------------------------------------------------------------------------
# Meaningless scenarios (issue 14 item 6): waypoints the ASV can never reach
# --------------------------------------------------------------------------------------------------
def _surface(shape: str = "cylinder", **fields: float) -> dict:
    """An obstacle from the floor of case2's tank up through the surface."""
    return {"shape": shape, "z_min": -2.5, "z_max": 0.0, **({"yaw": 0.0} if shape == "box" else {}), **fields}


def _wall_across(x: float, gap: float = 0.0, y_gap: float = 2.0, z_max: float = 0.0) -> Callable[[dict], None]:
    """A 0.2 m thick wall across the 4 m wide tank at ``x``, with a gap of ``gap`` m centred on ``y_gap``."""

    def mutate(d: dict) -> None:
        lo, hi = y_gap - 0.5 * gap, y_gap + 0.5 * gap
        for y0, y1 in ((0.0, lo), (hi, 4.0)):
            if y1 - y0 > 0.0:
                d["obstacles"].append(_surface("box", x=x, y=0.5 * (y0 + y1), size_x=0.2, size_y=y1 - y0,
                                               z_max=z_max))

    return mutate


def _ring_around(x: float, y: float, inner: float) -> Callable[[dict], None]:
    """Four surface boxes closing a square of side ``2 * inner`` around (x, y)."""

    def mutate(d: dict) -> None:
        t, side = 0.1, 2 * inner + 0.2
        d["obstacles"] += [
            _surface("box", x=x, y=y + inner + 0.5 * t, size_x=side, size_y=t),
            _surface("box", x=x, y=y - inner - 0.5 * t, size_x=side, size_y=t),
            _surface("box", x=x + inner + 0.5 * t, y=y, size_x=t, size_y=side),
            _surface("box", x=x - inner - 0.5 * t, y=y, size_x=t, size_y=side),
        ]

    return mutate


def _then(*mutations: Callable[[dict], None]) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        for m in mutations:
            m(d)

    return mutate


HALF_BEAM_ASV = 0.5 * min(ASV_HULL[0], ASV_HULL[1])  # the disk the ASV hull covers at any heading

# (id, mutation of case2, field named, text). case2: start (0.6, 2.0), target (4.4, 2.0), tank 5 x 4.
MEANINGLESS: list[tuple[str, Callable[[dict], None], str, str]] = [
    ("target inside a surface-piercing cylinder", _append_obstacle(_surface(x=4.4, y=2.0, radius=0.3)),
     "path[0]", "inside obstacles[1]"),
    ("target inside a box reaching the ASV's draft", _append_obstacle(
        {**_surface("box", x=4.4, y=2.0, size_x=0.3, size_y=0.3), "z_min": -0.5, "z_max": -0.05}),
     "path[0]", "inside obstacles[1]"),
    ("target against a surface cylinder", _append_obstacle(_surface(x=4.4, y=2.5 + 0.1, radius=0.5)),
     "path[0]", "from obstacles[1]"),
    ("waypoint inside a surface buoy", _then(_append_obstacle(_surface(x=3.0, y=2.0, radius=0.3)),
                                             _put([[3.0, 2.0], [4.4, 2.0]], "path")), "path[0]", "inside"),
    ("second waypoint inside a surface buoy", _then(_append_obstacle(_surface(x=3.5, y=3.0, radius=0.3)),
                                                    _put([[4.4, 2.0], [3.5, 3.0], [4.4, 2.0]], "path")),
     "path[1]", "inside"),
    ("target behind a wall across the tank", _wall_across(3.5), "path[0]", "cut off"),
    ("target behind a wall reaching the ASV's draft", _wall_across(3.5, z_max=-0.05), "path[0]", "cut off"),
    # Under 0.43 m (the beam less the grid's half diagonal, both sides) a gap is always refused; between
    # that and the 0.5 m beam it may be accepted (the check errs towards accepting), from 0.5 m it is.
    ("target behind a wall with a 0.4 m gap", _wall_across(3.5, gap=0.4), "path[0]", "cut off"),
    ("target inside a ring of boxes", _ring_around(4.4, 2.0, 0.4), "path[0]", "cut off"),
    ("first waypoint behind a wall, target not", _then(_wall_across(3.5), _put([[4.4, 2.0], [3.0, 2.0]], "path")),
     "path[0]", "cut off"),
]


@pytest.mark.parametrize(("mutate", "field", "needle"), [m[1:] for m in MEANINGLESS], ids=[m[0] for m in MEANINGLESS])
def test_unreachable_waypoints_are_refused(mutate: Callable[[dict], None], field: str, needle: str) -> None:
    data = copy.deepcopy(load("case2").to_dict())
    mutate(data)
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(data, source="case2-mutated")
    assert info.value.field == field, str(info.value)
    assert needle in str(info.value) and len(str(info.value).splitlines()) == 1


MEANINGFUL: list[tuple[str, Callable[[dict], None]]] = [
    # The hull (0.5 m beam) fits through a gap of exactly its beam: the check errs only towards accepting.
    ("wall with a gap of the ASV's beam", _wall_across(3.5, gap=2 * HALF_BEAM_ASV)),
    ("wall with a gap near a side wall", _wall_across(3.5, gap=0.6, y_gap=0.3)),
    ("submerged wall across the tank (the ASV passes over)", _wall_across(3.5, z_max=-0.3)),
    ("target just over the half beam from a surface buoy",
     _append_obstacle(_surface(x=4.4, y=2.0 + 0.3 + HALF_BEAM_ASV + 1e-6, radius=0.3))),
    ("ring with the target outside it", _ring_around(3.0, 3.0, 0.45)),
    ("surface buoy between start and target", _append_obstacle(_surface(x=3.5, y=2.6, radius=0.4))),
]


@pytest.mark.parametrize("mutate", [m[1] for m in MEANINGFUL], ids=[m[0] for m in MEANINGFUL])
def test_reachable_waypoints_are_accepted(mutate: Callable[[dict], None]) -> None:
    data = copy.deepcopy(load("case2").to_dict())
    mutate(data)
    Scenario.from_dict(data)


def test_reachability_in_the_largest_tank(monkeypatch: pytest.MonkeyPatch) -> None:
    """A 100 m tank is gridded coarser (0.25 m: 400 x 400 cells, not 2000 x 2000); a true cut-off is still
    found. The grid's size is read where it is labelled, not timed (these machines are shared)."""
    from scipy import ndimage

    grids: list[tuple[int, ...]] = []
    label = ndimage.label

    def spy(free: np.ndarray, *args: object, **kwargs: object) -> object:
        grids.append(free.shape)
        return label(free, *args, **kwargs)

    monkeypatch.setattr(ndimage, "label", spy)
    base = load("empty").to_dict()
    base.update(tank={"length": 100.0, "width": 100.0, "depth": 2.5}, path=[[99.0, 99.0]])
    wall = {"shape": "box", "x": 50.0, "y": 50.0, "size_x": 0.2, "size_y": 100.0, "z_min": -2.5, "z_max": 0.0}
    gap = [{**wall, "y": 25.0 - 0.25, "size_y": 50.0 - 0.5}, {**wall, "y": 75.0 + 0.25, "size_y": 50.0 - 0.5}]
    Scenario.from_dict({**base, "obstacles": gap})  # a gap of exactly the beam at y = 50
    with pytest.raises(ScenarioError, match="cut off"):
        Scenario.from_dict({**base, "obstacles": [wall]})
    assert grids and all(shape == (400, 400) for shape in grids), grids


# --------------------------------------------------------------------------------------------------
# Starts that would end at the first step, YAML merge keys, rounded pi (a scenario review)
# --------------------------------------------------------------------------------------------------
def _case1_with(**changes: dict) -> dict:
    data = load("case1").to_dict()
    for key, values in changes.items():
        data[key] = {**data[key], **values}
    return data


@pytest.mark.parametrize(("auv", "needle"), [
    ({"z": -0.15}, "the AUV starts under the ASV"),  # touched the ASV's hull at step 0
    ({"z": -0.23}, "the AUV starts under the ASV"),  # 3 mm below the draft: inside the 0.01 m clearance
    ({"z": -2.373}, "0.01 m off the floor"),  # the floor bound itself: it settled into the floor at step 0
])
def test_a_start_that_collides_at_the_first_step_is_refused(auv: dict, needle: str) -> None:
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(_case1_with(auv=auv))
    assert needle in str(info.value) and "auv.z" in str(info.value)


def test_starts_just_clear_of_the_asv_and_the_floor_run_without_a_collision() -> None:
    for auv in ({"z": -0.237}, {"z": -2.363}, {"x": 1.5, "z": -0.15}):  # below the draft; off the floor; aside
        env = dogwalk_env.parallel_env(scenario=Scenario.from_dict(_case1_with(auv=auv)))
        env.reset(seed=0)
        infos = env.step({a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents})[4]
        assert infos["auv"]["outcome"] != "collision", (auv, infos["auv"])


def test_yaml_merge_keys_are_read_and_repeated_keys_still_refused(tmp_path: Path) -> None:
    text = ("name: merged\ntank: {length: 5.0, width: 4.0, depth: 2.5}\nobstacles: []\n"
            "asv: &start {x: 0.6, y: 2.0, yaw: 0.0}\nauv: {<<: *start, z: -1.5}\npath: [[4.4, 2.0]]\n"
            "time_limit: 60.0\n")
    (tmp_path / "m.yaml").write_text(text)
    assert from_yaml(tmp_path / "m.yaml").auv == AUVStart(x=0.6, y=2.0, z=-1.5, yaw=0.0)
    (tmp_path / "d.yaml").write_text(text.replace("z: -1.5}", "z: -1.5, x: 0.7, x: 0.8}"))
    with pytest.raises(ScenarioError, match="duplicate key 'x'"):
        from_yaml(tmp_path / "d.yaml")


def test_a_rounded_pi_is_stored_as_pi_on_either_side() -> None:
    for written, stored in ((3.1415926, math.pi), (-3.1415926, -math.pi), (3.14159265359, math.pi), (3.1415, 3.1415)):
        assert Scenario.from_dict(_case1_with(asv={"yaw": written})).asv.yaw == stored


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"name": ""}, "name must be a non-empty string"), ({"name": 5}, "name must be a non-empty string"),
    ({"n_obstacles": 101}, "<= 100"), ({"n_obstacles": ("1", "2")}, "pair of ints"),
    ({"n_obstacles": (0.5, 2.7)}, "pair of ints"),
])
def test_random_scenario_names_a_bad_argument(kwargs: dict, needle: str) -> None:
    """They read as "no feasible scenario in 200 attempts": the draw loop redraws on any ScenarioError."""
    with pytest.raises(ValueError, match=needle):
        random_scenario(0, **kwargs)
