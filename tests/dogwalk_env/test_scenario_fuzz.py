"""Fuzz the scenario loader (issue 14 item 6): whatever a file or a dict holds, ``load`` and
``Scenario.from_dict`` either return a valid scenario, every number finite and within its physical bound,
or raise :class:`ScenarioError`; never any other exception.

Inputs: mutations of the built-ins' dicts (random fields replaced by huge integers, floats with nan and
inf, strings, nested lists and mappings, None, booleans; keys deleted or added), and raw bytes (random
text in YAML's alphabet, built-in files with bytes spliced in, invalid UTF-8). Bounded: a few hundred
examples per test, well under 30 s in all; no example database is written (``database=None``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dogwalk_env import scenarios
from dogwalk_env.hulls import ASV_DRAFT
from dogwalk_env.scenarios import Box, Scenario, ScenarioError, load, names
from dogwalk_env.scenarios import limits

FUZZ = settings(max_examples=200, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
BUILTIN_DICTS = {name: load(name).to_dict() for name in names()}
BUILTIN_TEXTS = {name: (Path(scenarios.__file__).parent / f"{name}.yaml").read_bytes() for name in names()}

# Leaves: what YAML (or a caller's dict) can put in a field, biased towards edge values.
_NUMBERS = st.one_of(
    st.integers(),
    st.integers(min_value=-(10**450), max_value=10**450),  # past float range: 400-digit integers
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-5.0, max_value=120.0),  # plausible values, so some mutants stay valid
    st.sampled_from([0, -0.0, 1e-300, 1e300, math.pi, -math.pi, 3.2, 0.5, 0.51, 3600.0, 3600.5, 100.0]),
)
_LEAVES = st.one_of(st.none(), st.booleans(), _NUMBERS, st.text(max_size=12),
                    st.sampled_from(["1e3", "nan", "cylinder", "box", "", "\n", "x" * 200]))
_VALUES = st.recursive(
    _LEAVES,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)


def _get(doc: Any, path: tuple) -> Any:
    for key in path:
        doc = doc[key]
    return doc


def _paths(node: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every key/index path into a document, the root's children first."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        yield (*prefix, key)
        yield from _paths(child, (*prefix, key))


_NUDGES = st.one_of(st.floats(-1.0, 1.0), st.sampled_from([1e-9, -1e-9, 0.25, -0.25, 2.0, -2.0, 10.0]))


@st.composite
def mutated_documents(draw: st.DrawFn, nudge_only: bool = False) -> dict:
    """A built-in's dict with one to four fields nudged (a number moved a little: often still valid, or
    just past a bound), replaced, deleted or added; ``nudge_only``: numbers nudged, nothing else."""
    doc = copy.deepcopy(BUILTIN_DICTS[draw(st.sampled_from(names()))])
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(doc))
        if nudge_only:
            paths = [p for p in paths if isinstance(_get(doc, p), float)]
        path = draw(st.sampled_from(paths))
        parent = _get(doc, path[:-1])
        actions = ["nudge"] if nudge_only else ["nudge", "nudge", "nudge", "replace", "replace", "delete", "add"]
        action = draw(st.sampled_from(actions))
        old = parent[path[-1]]
        if action == "nudge" and isinstance(old, float):
            parent[path[-1]] = old + draw(_NUDGES)
        elif action in ("nudge", "replace"):
            parent[path[-1]] = draw(_VALUES)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=6))] = draw(_VALUES)
        else:
            parent.append(draw(_VALUES))
    return doc


_YAML_ALPHABET = st.sampled_from(list("[]{}:,-?&*!|>#%@`'\"\n\t .0123456789eE+abc_") + ["\u00e9", "\ufeff", "\0"])
_RAW_FILES = st.one_of(
    st.binary(max_size=400),
    st.text(_YAML_ALPHABET, max_size=300).map(lambda s: s.encode("utf-8")),
    st.text(max_size=200).map(lambda s: s.encode("utf-8", "surrogatepass")),
)


@st.composite
def spliced_files(draw: st.DrawFn) -> bytes:
    """A built-in file with a few byte ranges replaced by random bytes or YAML punctuation."""
    raw = bytearray(BUILTIN_TEXTS[draw(st.sampled_from(names()))])
    for _ in range(draw(st.integers(1, 3))):
        at = draw(st.integers(0, len(raw)))
        cut = draw(st.integers(0, 8))
        raw[at:at + cut] = draw(st.binary(max_size=6) | st.text(_YAML_ALPHABET, max_size=6).map(str.encode))
    return bytes(raw)


def _numbers(node: Any) -> Iterator[float]:
    if isinstance(node, dict):
        for value in node.values():
            yield from _numbers(value)
    elif isinstance(node, list):
        for value in node:
            yield from _numbers(value)
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield node


def assert_valid(scenario: Scenario) -> None:
    """Everything a returned scenario promises: finite numbers, each within its physical bound."""
    assert isinstance(scenario, Scenario)
    for value in _numbers(scenario.to_dict()):
        assert isinstance(value, float) and math.isfinite(value), value
    tank = scenario.tank
    assert limits.MIN_TANK_SIDE <= tank.length <= limits.MAX_TANK_SIDE
    assert limits.MIN_TANK_SIDE <= tank.width <= limits.MAX_TANK_SIDE
    assert limits.MIN_TANK_DEPTH <= tank.depth <= limits.MAX_TANK_DEPTH
    assert 0.0 < scenario.time_limit <= limits.MAX_TIME_LIMIT
    assert math.hypot(*scenario.current) <= limits.MAX_CURRENT
    assert len(scenario.obstacles) <= limits.MAX_OBSTACLES
    assert 1 <= len(scenario.path) <= limits.MAX_WAYPOINTS
    assert 0 < len(scenario.name) <= limits.MAX_NAME_CHARS and len(scenario.name.splitlines()) == 1
    eps = 1e-9
    for o in scenario.obstacles:
        x_lo, x_hi, y_lo, y_hi = o.extent()
        assert -eps <= x_lo <= x_hi <= tank.length + eps and -eps <= y_lo <= y_hi <= tank.width + eps
        assert -tank.depth - eps <= o.z_min < o.z_max <= eps
        if isinstance(o, Box):
            assert abs(o.yaw) <= math.pi and o.size_x > 0.0 and o.size_y > 0.0
        else:
            assert o.radius > 0.0
    for x, y, yaw in ((scenario.asv.x, scenario.asv.y, scenario.asv.yaw),
                      (scenario.auv.x, scenario.auv.y, scenario.auv.yaw)):
        assert 0.0 < x < tank.length and 0.0 < y < tank.width and abs(yaw) <= math.pi
    assert -tank.depth < scenario.auv.z < 0.0
    for x, y in scenario.path:
        assert 0.0 < x < tank.length and 0.0 < y < tank.width
        for o in scenario.obstacles:
            if o.z_max > -ASV_DRAFT:  # no waypoint inside an obstacle the ASV cannot pass over
                assert o.footprint_distance(x, y) > 0.0
    assert Scenario.from_dict(scenario.to_dict()) == scenario


def _outcome(call: Any, *args: Any) -> Scenario | ScenarioError:
    """The call's result, or the ScenarioError it raised; any other exception fails the test."""
    try:
        return call(*args)
    except ScenarioError as err:
        message = str(err)
        assert message and len(message.splitlines()) == 1, message
        return err


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("scenario-fuzz")


@FUZZ
@given(doc=mutated_documents() | mutated_documents(nudge_only=True))
def test_mutated_dicts_load_or_raise_scenario_error(fuzz_dir: Path, doc: dict) -> None:
    result = _outcome(Scenario.from_dict, doc)
    if isinstance(result, Scenario):
        assert_valid(result)
    # The same document as a file: the same verdict, the error naming the file.
    path = fuzz_dir / "mutated.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True), encoding="utf-8")
    from_file = _outcome(load, path)
    if isinstance(result, Scenario):
        assert from_file == result
    else:
        assert isinstance(from_file, ScenarioError) and str(path) in str(from_file)


@FUZZ
@given(raw=_RAW_FILES | spliced_files())
def test_raw_bytes_load_or_raise_scenario_error(fuzz_dir: Path, raw: bytes) -> None:
    path = fuzz_dir / "raw.yaml"
    path.write_bytes(raw)
    result = _outcome(load, path)
    if isinstance(result, Scenario):
        assert_valid(result)
    else:
        assert str(path) in str(result)


@settings(FUZZ, max_examples=100)
@given(doc=st.dictionaries(st.sampled_from([*BUILTIN_DICTS["case2"], "shape", "x", "radius"]), _VALUES, max_size=9))
def test_random_documents_raise_scenario_error(doc: dict) -> None:
    result = _outcome(Scenario.from_dict, doc)
    if isinstance(result, Scenario):  # (practically never: every field would have to be right)
        assert_valid(result)
