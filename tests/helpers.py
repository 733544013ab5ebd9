"""Helpers shared by the tests: one episode through the runner, a single-env reference loop, and the
batched env stepped beside single envs.

``reference_episode`` steps a plain :class:`~dogwalk_env.DogWalkParallelEnv` with a single-form policy; it
exists only as the oracle that the batched runner (:func:`dogwalk_policies.runner.run_episodes`) is
checked against, so it is deliberately written without the runner's code.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import dogwalk_env
from dogwalk import registry
from dogwalk_env.scenarios import Scenario, load
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import AUVController
from dogwalk_policies.runner import EpisodeResult, run_episode

#: Step cap of every loop written in the tests: the longest built-in episode (300 s at 0.1 s) + 1.
MAX_STEPS = 3001
AGENTS = ("asv", "auv")
#: The controllers' unit tests' control step and Omega_S half-sizes (normalised image coordinates).
CONTROL_DT = 0.1
SAFE_AREA = (0.375, 100.0 / 240.0)


def auv_at_rest(cfg: DogWalkingConfig, sonar_range: float | None = None
                ) -> tuple[AUVController, dict[str, slice], np.ndarray]:
    """A single AUV controller, its observation fields and an observation with the ASV's tag centred
    (V u^U = 0) at the reference depth and nothing in any sonar sector; ``sonar_range`` set when given
    (4.0: nothing in view)."""
    env = dogwalk_env.parallel_env(scenario="case1")
    f = env.observation_fields("auv")
    obs = np.zeros(env.observation_space("auv").shape, dtype=np.float32)
    obs[f["tag_detected"]] = 1.0
    obs[f["depth"]] = cfg.depth_ref
    obs[f["sonar_sectors"]] = env.config.sonar_max_range  # D12 would store a 0 m return in every sector
    if sonar_range is not None:
        obs[f["sonar_range"]] = sonar_range
    return AUVController(f, CONTROL_DT, SAFE_AREA, cfg), f, obs


def write_short_scenario(directory: Path, time_limit: float, base: str = "empty", name: str = "short") -> str:
    """A copy of a built-in scenario with a short time limit, written as YAML; returns its path."""
    data = load(base).to_dict()
    data["name"], data["time_limit"] = name, time_limit
    path = Path(directory) / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return str(path)


def episode(policy: str, scenario: str | Scenario, seed: int = 0, noise: bool = False,
            keep_trace: bool = True) -> EpisodeResult:
    """One episode of a registered policy through the runner, in the preset it runs in (a learned policy's
    training preset, as ``dogwalk evaluate`` runs it)."""
    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    preset, _ = registry.run_preset(policy)
    return run_episode(registry.get(policy), sc, seed, sensor_noise=noise, keep_trace=keep_trace,
                       env_kwargs={"preset": preset})


def reference_episode(policy: str, scenario: str | Scenario, seed: int = 0, noise: bool = False) -> dict[str, Any]:
    """The episode on the single env: outcome, reward, times, true positions, observations, levels."""
    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=noise)
    pol = registry.get(policy).make(env)
    obs, infos = env.reset(seed=seed)
    pol.reset(seed)
    times, xyz, seen = [0.0], {a: [infos[a]["true_pose"][:3]] for a in env.possible_agents}, [infos["asv"]["tag_in_safe_area"]]
    observations = {a: [obs[a]] for a in env.possible_agents}
    levels: set[int] = set()
    total, outcome = 0.0, "timeout"
    cap = int(np.ceil(env.scenario.time_limit / env.config.dt)) + 1
    for _ in range(min(cap, MAX_STEPS)):
        actions = pol.act(obs)
        levels |= {r.level for r in pol.records().values()}
        obs, rewards, _, _, infos = env.step(actions)
        total += rewards["asv"]
        times.append(infos["asv"]["time"])
        seen.append(infos["asv"]["tag_in_safe_area"])
        for a in env.possible_agents:
            xyz[a].append(infos[a]["true_pose"][:3])
            observations[a].append(obs[a])
        if not env.agents:
            outcome = infos["asv"]["outcome"]
            break
    return {"outcome": outcome, "reward": total, "times": np.array(times), "levels": sorted(levels),
            "xyz": {a: np.array(v) for a, v in xyz.items()}, "seen": np.array(seen),
            "observations": {a: np.array(v) for a, v in observations.items()}}


def compare_batched_with_single(scenario: Any, n: int, steps: int, scale: float, *, seed: int = 11,
                                action_seed: int = 3, **env_kwargs: Any) -> int:
    """Step a batch of n tanks and n single envs (tank i seeded ``tank_seed(seed, i)``) side by side with
    the same random actions, checking observations, rewards, ends and infos bit for bit, the auto-resets
    included; ``scenario`` is one for all tanks or a list; returns the number of auto-resets seen."""
    from dogwalk_env.batched import BatchedDogWalkEnv, tank_seed
    from dogwalk_env.layout import REWARD_TERMS

    batch = BatchedDogWalkEnv(n, scenario=scenario, **env_kwargs)
    obs, infos = batch.reset(seed=seed)
    singles = [dogwalk_env.parallel_env(scenario=scenario if not isinstance(scenario, list) else scenario[i],
                                        **env_kwargs) for i in range(n)]
    for i, env in enumerate(singles):
        o, info = env.reset(seed=tank_seed(seed, i))
        for a in AGENTS:
            assert o[a].tobytes() == obs[a][i].tobytes()
            assert info[a]["true_pose"].tobytes() == infos["true_pose"][a][i].tobytes()
    rng = np.random.default_rng(action_seed)
    resets = 0
    for _ in range(steps):
        acts = {a: scale * rng.uniform(-1, 1, (n, batch.action_space(a).shape[0])) for a in AGENTS}
        obs, rew, term, trunc, infos = batch.step(acts)
        for i, env in enumerate(singles):
            o, r, te, tr, info = env.step({a: acts[a][i] for a in AGENTS})
            ended = bool(infos["_final_obs"][i])
            assert ended == (not env.agents)
            src_obs = infos["final_obs"] if ended else obs
            final = infos["final_info"]
            for a in AGENTS:
                assert o[a].tobytes() == src_obs[a][i].tobytes()
                assert info[a]["true_pose"].tobytes() == final["true_pose"][a][i].tobytes()
                assert abs(r[a] - rew[a][i]) <= 1e-12
                assert te[a] == term[a][i] and tr[a] == trunc[a][i]
                assert info[a]["clearance"] == final["clearance"][a][i]
                assert info[a]["tag_visible"] == final["tag_visible"][a][i]
            for name in REWARD_TERMS:
                assert abs(info["asv"]["reward_terms"][name] - final["reward_terms"][name][i]) <= 1e-12
            assert info["asv"]["outcome"] == BatchedDogWalkEnv.outcome_names(final["outcome"])[i]
            assert info["asv"]["waypoint_index"] == final["waypoint_index"][i]
            if ended:
                resets += 1
                o, info = env.reset()  # the single env continues its own generators, as tank i does
                for a in AGENTS:
                    assert o[a].tobytes() == obs[a][i].tobytes()
                assert infos["time"][i] == 0.0 and infos["outcome"][i] == -1
    return resets


def benchmark_module(name: str) -> Any:
    """benchmarks/<name>.py as a module (the scripts import their ``common`` beside them)."""
    folder = Path(__file__).resolve().parents[1] / "benchmarks"
    sys.path.insert(0, str(folder))
    try:
        spec = importlib.util.spec_from_file_location(name, folder / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(folder))
    return module
