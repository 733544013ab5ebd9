"""Batched controllers equal the single ones bit for bit; per-tank reset.

The single controllers (dogwalk_policies.dog_walking, dogwalk_baselines.ibvs) are N = 1 views of the
batched ones (dogwalk_policies.batched), which run the kernels of dogwalk_policies.kernels; these tests
check that row i of a batch
gives exactly the actions and records of a single controller on tank i, over full episodes, in open
loop (recorded observation streams) and in closed loop (BatchedDogWalkEnv against single envs).
"""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk import registry
from dogwalk.families import random_tank
from dogwalk_env.batched import BatchedDogWalkEnv, tank_seed
from dogwalk_env.scenarios import load
from dogwalk_policies.base import MultiAgentPolicy
from dogwalk_policies.batched import BatchedPolicy
from dogwalk_policies.spec import PerTankPolicy
from tests.helpers import reference_episode

AGENTS = ("asv", "auv")
PAPER = ("case1", "case2", "case3", "obscured_tank")
POLICIES = ("dog_walking", "dog_walking_paper", "ibvs")
MAX_STEPS = 3100  # step cap of every loop here: the longest episode (obscured tank, 300 s at dt = 0.1 s) + 1


def _replay_single(policy: MultiAgentPolicy, streams: dict[str, np.ndarray]) -> tuple[dict, dict]:
    """Actions and records of a fresh single policy fed one episode's observation streams."""
    policy.reset(0)
    steps = min(len(streams["asv"]) - 1, MAX_STEPS)  # the last observation gets no action
    actions = {a: [] for a in AGENTS}
    records = {a: [] for a in AGENTS}
    for t in range(steps):
        out = policy.act({a: streams[a][t] for a in AGENTS})
        for a in AGENTS:
            actions[a].append(out[a])
            records[a].append(policy.records()[a])
    return actions, records


def _episodes(scenarios: list, noise: bool) -> list:
    return [reference_episode("dog_walking", sc, seed=7, noise=noise) for sc in scenarios]


@pytest.mark.parametrize("noise", [False, True])
@pytest.mark.parametrize("name", POLICIES)
def test_batched_equals_single_over_full_episodes(name: str, noise: bool) -> None:
    """Open loop: the four paper scenarios and six random tanks, full episodes, every row at once."""
    scenarios = list(PAPER) + [random_tank(2, i) for i in range(6)]
    results = _episodes(scenarios, noise)
    env = dogwalk_env.parallel_env(scenario="case1")
    single = registry.get(name).make(env)
    batch = registry.get(name).make_batched(env, len(results))
    length = max(len(r["times"]) - 1 for r in results)
    assert length > 1500  # the obscured tank's full episode (~1785 steps) is in the batch
    expected = [_replay_single(single, r["observations"]) for r in results]
    batch.reset()
    compared = 0
    for t in range(min(length, MAX_STEPS)):
        # Tank k sees episode k's observation at t (its last one, ignored, after it ended).
        obs = {a: np.stack([r["observations"][a][min(t, len(r["times"]) - 2)] for r in results]) for a in AGENTS}
        out = batch.act(obs)
        for k, (acts, recs) in enumerate(expected):
            if t >= len(acts["asv"]):
                continue
            for a in AGENTS:
                assert out[a][k].tobytes() == acts[a][t].tobytes(), (name, k, t, a)
                assert batch.records(k)[a] == recs[a][t], (name, k, t, a)
            compared += 1
    assert compared == sum(len(acts["asv"]) for acts, _ in expected)
    # The replay is the episode itself: the levels are the ones the episode saw (dog walking).
    if name == "dog_walking":
        for r, (_, recs) in zip(results, expected):
            assert sorted({x.level for a in AGENTS for x in recs[a]}) == r["levels"]


def _run_closed_loop(name: str, scenarios: list, noise: bool, seed: int, steps: int) -> list[int]:
    """BatchedDogWalkEnv + batched policy vs single envs + single policies; returns each tank's resets."""
    n = len(scenarios)
    env = BatchedDogWalkEnv(n, scenario=scenarios, sensor_noise=noise)
    batch = registry.get(name).make_batched(env)
    obs, _ = env.reset(seed=seed)
    batch.reset()
    singles = [dogwalk_env.parallel_env(scenario=sc, sensor_noise=noise) for sc in scenarios]
    pols = [registry.get(name).make(e) for e in singles]
    sobs = []
    for i, (e, p) in enumerate(zip(singles, pols)):
        sobs.append(e.reset(seed=tank_seed(seed, i))[0])
        p.reset(0)
    resets = [0] * n
    for _ in range(min(steps, MAX_STEPS)):
        out = batch.act(obs)
        sacts = [p.act(o) for p, o in zip(pols, sobs)]
        for i, (p, act) in enumerate(zip(pols, sacts)):
            for a in AGENTS:
                assert out[a][i].tobytes() == act[a].tobytes()
                assert batch.records(i)[a] == p.records()[a]
        obs, _, _, _, infos = env.step(out)
        batch.reset(infos["_final_obs"])  # per-tank reset of the controllers that start a new episode
        for i, (e, p) in enumerate(zip(singles, pols)):
            sobs[i] = e.step(sacts[i])[0]
            assert bool(infos["_final_obs"][i]) == (not e.agents)
            if not e.agents:
                resets[i] += 1
                sobs[i] = e.reset()[0]  # continues its own generator, as tank i does
                p.reset(0)
            for a in AGENTS:
                assert sobs[i][a].tobytes() == obs[a][i].tobytes()
    return resets


@pytest.mark.parametrize("name", POLICIES)
def test_closed_loop_with_per_tank_auto_reset(name: str) -> None:
    """Tanks end at different times (short time limits) and restart while the others run on."""
    scenarios = [load("case3").replace(time_limit=3.0), random_tank(0, 1).replace(time_limit=5.5),
                 load("case1").replace(time_limit=12.0)]
    resets = _run_closed_loop(name, scenarios, noise=True, seed=4, steps=150)
    assert min(resets) >= 1 and resets[0] >= 4  # every tank restarted; the 3 s one about every 30 steps


def test_closed_loop_full_episodes_random_tanks() -> None:
    """Closed loop over whole episodes of random tanks, with noise (tank i seeded by tank_seed)."""
    scenarios = [random_tank(9, i) for i in range(3)]
    steps = int(max(sc.time_limit for sc in scenarios) / 0.1) + 2
    assert min(_run_closed_loop("dog_walking", scenarios, noise=True, seed=1, steps=steps)) >= 1


def test_reset_mask_resets_only_those_rows() -> None:
    env = BatchedDogWalkEnv(3, scenario="case3")
    batch = registry.get("dog_walking").make_batched(env)
    fresh = registry.get("dog_walking").make_batched(env)
    obs, _ = env.reset(seed=0)
    batch.reset()
    for _ in range(200):  # long enough for the timers and the path follower to hold state
        obs, *_ = env.step(batch.act(obs))
    before = {a: c.state.copy() for a, c in batch.controllers.items()}
    assert all(not np.array_equal(before[a][0], fresh.controllers[a].state[0]) for a in AGENTS)
    mask = np.array([False, True, False])
    batch.reset(mask)
    for a, c in batch.controllers.items():
        np.testing.assert_array_equal(c.state[1], fresh.controllers[a].state[1])
        np.testing.assert_array_equal(c.state[[0, 2]], before[a][[0, 2]])
    assert batch.records(1)["auv"] == fresh.records(1)["auv"] and batch.records(1)["asv"].level == 0


def test_batched_policy_checks() -> None:
    env = BatchedDogWalkEnv(2, scenario="case1")
    assert registry.get("dog_walking").compiled_batch and registry.get("ibvs").compiled_batch
    assert not registry.get("random").compiled_batch
    assert isinstance(registry.get("random").make_batched(env), PerTankPolicy)  # one copy per tank
    pol = registry.get("ibvs").make_batched(env)
    assert isinstance(pol, BatchedPolicy) and pol.n_envs == 2
    with pytest.raises(ValueError, match="shape"):
        pol.act({"asv": np.zeros((3, env.observation_space("asv").shape[0]), np.float32)})
    # The two controllers share no mutable object (fully distributed).
    a, u = pol.controllers["asv"], pol.controllers["auv"]
    assert a.state is not u.state and a.rec is not u.rec
