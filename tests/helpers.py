"""Helpers shared by the tests: one episode through the runner, and a single-env reference loop.

``reference_episode`` steps a plain :class:`~dogwalk_env.DogWalkParallelEnv` with a single-form policy; it
exists only as the oracle that the batched runner (:func:`dogwalk_policies.runner.run_episodes`) is
checked against, so it is deliberately written without the runner's code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

import dogwalk_env
from dogwalk import registry
from dogwalk_env.scenarios import Scenario, load
from dogwalk_policies.runner import EpisodeResult, run_episode

#: Step cap of every loop written in the tests: the longest built-in episode (300 s at 0.1 s) + 1.
MAX_STEPS = 3001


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
