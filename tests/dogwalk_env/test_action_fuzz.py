"""Fuzzing actions (issue 14): every interface takes a well-formed action or refuses it with a ValueError
or TypeError that changes nothing. A twin env that never saw the bad actions must stay bit for bit
equal; nothing else may be raised. Bounded example counts keep it under a minute in CI."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dogwalk_env
from dogwalk_env.batched import BatchedDogWalkEnv

SETTINGS = settings(max_examples=60, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
REFUSED = (ValueError, TypeError)

_floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), st.just(1e308),
                    st.integers(-10**30, 10**30), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1.0, -1.0, 2.0]))


def _bad_value() -> st.SearchStrategy[Any]:
    """Arrays of any shape and value, odd Python objects, strings, nested lists, huge integers."""
    arrays = st.builds(lambda shape, fill: np.full(shape, fill, dtype=np.float64),
                       st.lists(st.integers(0, 7), min_size=0, max_size=3).map(tuple), _floats)
    return st.one_of(arrays, st.lists(_floats, max_size=8), st.text(max_size=5), st.none(), st.just(10**400),
                     st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
                     st.lists(st.lists(_floats, max_size=3), max_size=3), st.just(object()))


def _good(space: Any, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, space.shape).astype(np.float32)


@SETTINGS
@given(agent=st.sampled_from(["asv", "auv"]), bad=_bad_value(), seed=st.integers(0, 3))
def test_parallel_env(agent: str, bad: Any, seed: int) -> None:
    envs = [dogwalk_env.parallel_env(scenario="case1", sensor_noise=True) for _ in range(2)]
    for e in envs:
        e.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = {a: _good(envs[0].action_space(a), rng) for a in envs[0].possible_agents}
    try:
        envs[0].step({**actions, agent: bad})
        envs[1].step({**actions, agent: bad})  # accepted: the twin takes it too
    except REFUSED:
        pass
    for _ in range(3):
        outs = [e.step(actions) for e in envs]
        for a in envs[0].possible_agents:
            assert outs[0][0][a].tobytes() == outs[1][0][a].tobytes()


@SETTINGS
@given(bad=_bad_value(), which=st.sampled_from(["asv", "auv", "keys"]))
def test_batched_env(bad: Any, which: str) -> None:
    envs = [BatchedDogWalkEnv(3, scenario="random", sensor_noise=True, seed=1) for _ in range(2)]
    for e in envs:
        e.reset()
    rng = np.random.default_rng(0)
    actions = {a: np.stack([_good(envs[0].action_space(a), rng) for _ in range(3)]) for a in envs[0].possible_agents}
    bad_actions = {**actions, "robot": bad} if which == "keys" else {**actions, which: bad}
    try:
        envs[0].step(bad_actions)
        envs[1].step(bad_actions)
    except REFUSED:
        pass
    for _ in range(3):
        outs = [e.step(actions) for e in envs]
        for a in envs[0].possible_agents:
            assert outs[0][0][a].tobytes() == outs[1][0][a].tobytes()


@SETTINGS
@given(bad=_bad_value())
def test_aec_env(bad: Any) -> None:
    envs = [dogwalk_env.env(scenario="case1") for _ in range(2)]
    for e in envs:
        e.reset(seed=2)
    agent = envs[0].agent_selection
    try:
        envs[0].step(bad)
        envs[1].step(bad)
    except REFUSED:
        assert envs[0].agent_selection == agent  # still that agent's turn
    rng = np.random.default_rng(0)
    for _ in range(6):
        a = envs[0].agent_selection
        assert envs[1].agent_selection == a
        act = _good(envs[0].action_space(a), rng)
        for e in envs:
            e.step(act)
        assert envs[0].observe(a).tobytes() == envs[1].observe(a).tobytes()


@SETTINGS
@given(bad=_bad_value(), agent=st.sampled_from(["asv", "auv"]))
def test_single_agent_env(bad: Any, agent: str) -> None:
    pytest.importorskip("stable_baselines3")
    from dogwalk_baselines.rl.single_agent import SingleAgentEnv

    envs = [SingleAgentEnv(agent=agent, scenario="case1") for _ in range(2)]
    for e in envs:
        e.reset(seed=4)
    try:
        envs[0].step(bad)
        envs[1].step(bad)
    except REFUSED:
        pass
    rng = np.random.default_rng(1)
    for _ in range(3):
        act = _good(envs[0].action_space, rng)
        o0, o1 = envs[0].step(act)[0], envs[1].step(act)[0]
        assert o0.tobytes() == o1.tobytes()


@SETTINGS
@given(bad=_bad_value())
def test_vec_env(bad: Any) -> None:
    pytest.importorskip("stable_baselines3")
    from dogwalk_baselines.rl.vec_env import DogWalkVecEnv

    envs = [DogWalkVecEnv(4, learner="auv", scenario="case1", seed=0) for _ in range(2)]
    for e in envs:
        e.reset()
    try:
        envs[0].step(bad)
        envs[1].step(bad)
    except REFUSED:
        pass
    rng = np.random.default_rng(2)
    for _ in range(3):
        act = rng.uniform(-1, 1, (4, 6)).astype(np.float32)
        o0, o1 = envs[0].step(act)[0], envs[1].step(act)[0]
        assert o0.tobytes() == o1.tobytes()
