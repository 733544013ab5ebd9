"""Batched controllers equal the single ones bit for bit; per-tank reset; batched evaluation = single.

The single controllers (policies.dog_walking, baselines.ibvs) are N = 1 views of the batched ones
(policies.batched), which run the kernels of policies.kernels; these tests check that row i of a batch
gives exactly the actions and records of a single controller on tank i, over full episodes, in open
loop (recorded observation streams) and in closed loop (BatchedDogWalkEnv against single envs).
"""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env import evaluation
from dogwalk_env.batched import BatchedDogWalkEnv, tank_seed
from dogwalk_env.scenarios import load
from policies.base import MultiAgentPolicy
from policies.batched import BatchedPolicy, has_batched, make_batched_policy
from policies.registry import make_policy
from policies.rollout import rollout

AGENTS = ("asv", "auv")
PAPER = ("case1", "case2", "case3", "obscured_tank")
POLICIES = ("dog_walking", "ibvs")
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
    return [rollout("dog_walking", sc, seed=7, sensor_noise=noise) for sc in scenarios]


@pytest.mark.parametrize("noise", [False, True])
@pytest.mark.parametrize("name", POLICIES)
def test_batched_equals_single_over_full_episodes(name: str, noise: bool) -> None:
    """Open loop: the four paper scenarios and six random tanks, full episodes, every row at once."""
    scenarios = list(PAPER) + [evaluation.random_tank(2, i) for i in range(6)]
    results = _episodes(scenarios, noise)
    env = dogwalk_env.parallel_env(scenario="case1")
    single = make_policy(name, env)
    batch = make_batched_policy(name, env, n_envs=len(results))
    length = max(len(r.times) - 1 for r in results)
    assert length > 2000  # the obscured tank's full episode is in the batch
    expected = [_replay_single(single, r.observations) for r in results]
    batch.reset()
    compared = 0
    for t in range(min(length, MAX_STEPS)):
        # Tank k sees episode k's observation at t (its last one, ignored, after it ended).
        obs = {a: np.stack([r.observations[a][min(t, len(r.times) - 2)] for r in results]) for a in AGENTS}
        out = batch.act(obs)
        for k, (acts, recs) in enumerate(expected):
            if t >= len(acts["asv"]):
                continue
            for a in AGENTS:
                assert out[a][k].tobytes() == acts[a][t].tobytes(), (name, k, t, a)
                assert batch.records(k)[a] == recs[a][t], (name, k, t, a)
            compared += 1
    assert compared == sum(len(acts["asv"]) for acts, _ in expected)
    # The replay is the rollout itself: the recorded levels are the ones the rollout saw (dog walking).
    if name == "dog_walking":
        for r, (_, recs) in zip(results, expected):
            assert [x.level for x in recs["auv"]] == [x.level for x in r.records["auv"]]


def _run_closed_loop(name: str, scenarios: list, noise: bool, seed: int, steps: int) -> list[int]:
    """BatchedDogWalkEnv + batched policy vs single envs + single policies; returns each tank's resets."""
    n = len(scenarios)
    env = BatchedDogWalkEnv(n, scenario=scenarios, sensor_noise=noise)
    batch = make_batched_policy(name, env)
    obs, _ = env.reset(seed=seed)
    batch.reset()
    singles = [dogwalk_env.parallel_env(scenario=sc, sensor_noise=noise) for sc in scenarios]
    pols = [make_policy(name, e) for e in singles]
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
    scenarios = [load("case3").replace(time_limit=3.0), evaluation.random_tank(0, 1).replace(time_limit=5.5),
                 load("case1").replace(time_limit=12.0)]
    resets = _run_closed_loop(name, scenarios, noise=True, seed=4, steps=150)
    assert min(resets) >= 1 and resets[0] >= 4  # every tank restarted; the 3 s one about every 30 steps


def test_closed_loop_full_episodes_random_tanks() -> None:
    """Closed loop over whole episodes of random tanks, with noise (tank i seeded by tank_seed)."""
    scenarios = [evaluation.random_tank(9, i) for i in range(3)]
    steps = int(max(sc.time_limit for sc in scenarios) / 0.1) + 2
    assert min(_run_closed_loop("dog_walking", scenarios, noise=True, seed=1, steps=steps)) >= 1


def test_reset_mask_resets_only_those_rows() -> None:
    env = BatchedDogWalkEnv(3, scenario="case3")
    batch = make_batched_policy("dog_walking", env)
    fresh = make_batched_policy("dog_walking", env)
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
    assert has_batched("dog_walking") and has_batched("ibvs") and not has_batched("random")
    with pytest.raises(KeyError, match="no batched implementation"):
        make_batched_policy("random", env)
    pol = make_batched_policy("ibvs", env)
    assert isinstance(pol, BatchedPolicy) and pol.n_envs == 2
    with pytest.raises(ValueError, match="shape"):
        pol.act({"asv": np.zeros((3, env.observation_space("asv").shape[0]), np.float32)})
    # The two controllers share no mutable object (fully distributed).
    a, u = pol.controllers["asv"], pol.controllers["auv"]
    assert a.state is not u.state and a.rec is not u.rec


# ------------------------------------------------------------------------------- batched evaluation
def _evaluate_both(scenarios: list[str], episodes: int, seed: int, noise: bool = False) -> tuple:
    single = evaluation.evaluate(list(POLICIES), scenarios, episodes=episodes, seed=seed, noise=noise, batch=False,
                                 progress=False)
    batched = evaluation.evaluate(list(POLICIES), scenarios, episodes=episodes, seed=seed, noise=noise, batch=True,
                                  progress=False)
    return single, batched


def test_batched_evaluation_equals_single_on_random_tanks(monkeypatch: pytest.MonkeyPatch) -> None:
    single, _ = _evaluate_both(["random"], episodes=1, seed=3)  # warm-up of both paths (compiled kernels)
    single = evaluation.evaluate(list(POLICIES), ["random"], episodes=20, seed=3, batch=False, progress=False)

    def no_single(*args, **kwargs):  # the batched path must not fall back to per-episode rollouts
        raise AssertionError("run_episode called on the batched path")

    monkeypatch.setattr(evaluation, "run_episode", no_single)
    batched = evaluation.evaluate(list(POLICIES), ["random"], episodes=20, seed=3, batch=True, progress=False)
    assert batched.episodes == single.episodes
    assert batched.summary == single.summary
    outcomes = {r["outcome"] for r in single.episodes}
    assert len(single.episodes) == 40 and "success" in outcomes and len(outcomes) >= 2  # varied episodes


def test_batched_evaluation_equals_single_on_paper_scenarios() -> None:
    single, batched = _evaluate_both(list(PAPER), episodes=1, seed=0)
    assert batched.episodes == single.episodes and batched.summary == single.summary
    table = {(r["policy"], r["scenario"]): r["outcome"] for r in batched.episodes}
    assert table[("dog_walking", "case3")] == "success" and table[("ibvs", "case3")] != "success"
    assert {0, 1, 2} <= set(next(r for r in batched.episodes if r["scenario"] == "obscured_tank"
                                 and r["policy"] == "dog_walking")["levels_used"])


@pytest.mark.parametrize("scenarios, episodes", [(["random"], 10), (list(PAPER), 1)])
def test_noisy_batched_evaluation_equals_single(monkeypatch: pytest.MonkeyPatch, scenarios: list[str],
                                                episodes: int) -> None:
    """With sensor noise, tank k is seeded S + i like the single path's episode i: equal records."""
    single = evaluation.evaluate(list(POLICIES), scenarios, episodes=episodes, seed=5, noise=True, batch=False,
                                 progress=False)

    def no_single(*args, **kwargs):  # noisy specs run batched, not by per-episode rollouts
        raise AssertionError("run_episode called on the batched path")

    monkeypatch.setattr(evaluation, "run_episode", no_single)
    batched = evaluation.evaluate(list(POLICIES), scenarios, episodes=episodes, seed=5, noise=True, batch=True,
                                  progress=False)
    assert batched.episodes == single.episodes and batched.summary == single.summary
    assert all(r["noise"] for r in batched.episodes)
    assert len({r["outcome"] for r in single.episodes}) >= 2  # varied episodes, not one repeated result


def test_noise_changes_the_batched_records() -> None:
    """The per-tank seeds reach the noise: noisy and noiseless records of the same tanks differ."""
    noisy = evaluation.evaluate(["dog_walking"], ["random"], episodes=4, seed=5, noise=True, progress=False)
    clean = evaluation.evaluate(["dog_walking"], ["random"], episodes=4, seed=5, noise=False, progress=False)
    assert [r["asv_path_m"] for r in noisy.episodes] != [r["asv_path_m"] for r in clean.episodes]


def test_batched_evaluation_with_noise_and_traces() -> None:
    """Noisy runs batched: equal records; kept traces come from the single path."""
    single, batched = _evaluate_both(["case1"], episodes=2, seed=1, noise=True)
    assert batched.episodes == single.episodes
    ev = evaluation.evaluate(["dog_walking"], ["case1"], episodes=2, seed=0, keep_first_traces=True, progress=False)
    (idx, trace), = ev.traces.items()
    assert ev.specs[idx].episode == 0 and trace.outcome == ev.episodes[0]["outcome"]
    assert round(trace.time_s, 3) == ev.episodes[0]["time_s"]


def test_mixed_policies_keep_the_single_path_for_unbatched_ones() -> None:
    specs = evaluation.make_specs(["random", "ibvs"], evaluation.resolve_scenarios(["case1"]), 2, 0, False)
    assert [evaluation.batchable(s) for s in specs] == [False, False, True, True]
    noisy = evaluation.make_specs(["random", "ibvs"], evaluation.resolve_scenarios(["case1"]), 1, 0, True)
    assert [evaluation.batchable(s) for s in noisy] == [False, True]  # noise no longer forces the single path
    one, _ = evaluation.run_specs(specs, batch=False, progress=False)
    two, _ = evaluation.run_specs(specs, batch=True, progress=False)
    assert one == two
