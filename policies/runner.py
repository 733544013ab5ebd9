"""Run one policy on one scenario with one seed and collect what analysis needs.

Ground truth (paths, clearances) comes from ``infos`` and is used only here, for analysis; the
policy sees observations alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import dogwalk_env
from dogwalk_env.scenarios import Scenario
from policies.base import ControllerRecord, MultiAgentPolicy
from policies.registry import make_policy


@dataclass(kw_only=True)
class EpisodeResult:
    """Outcome and traces of one episode.

    Attributes:
        policy, scenario, seed, noise: What was run.
        outcome: "success", "collision", "formation_broken" or "timeout".
        time_s: Simulated time at the end (s).
        times: [T] time of each recorded step (s), starting with the reset at 0.
        asv_poses, auv_poses: [T, 6] true poses (tank frame) from infos.
        observations: {agent: [T, obs_dim]} what each controller saw.
        records: {agent: [ControllerRecord per step]} (T - 1 entries: one per action).
        clearance: [T] AUV hull distance to the nearest obstacle it could hit (m; inf if none).
        tag_in_safe: {agent: [T] bool} whether the other robot's tag was in that camera's Omega_S.
        reward: Sum of the team reward.
    """

    policy: str
    scenario: str
    seed: int
    noise: bool
    outcome: str
    time_s: float
    times: np.ndarray
    asv_poses: np.ndarray
    auv_poses: np.ndarray
    observations: dict[str, np.ndarray]
    records: dict[str, list[ControllerRecord]]
    clearance: np.ndarray
    tag_in_safe: dict[str, np.ndarray]
    reward: float
    fields: dict[str, dict[str, slice]] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.outcome == "success"

    @staticmethod
    def _path_length(poses: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1).sum())

    @property
    def asv_path_m(self) -> float:
        return self._path_length(self.asv_poses)

    @property
    def auv_path_m(self) -> float:
        return self._path_length(self.auv_poses)

    @property
    def min_clearance_m(self) -> float:
        return float(np.min(self.clearance)) if len(self.clearance) else float("inf")

    @property
    def levels_used(self) -> list[int]:
        """Levels any controller was at during the episode."""
        return sorted({r.level for recs in self.records.values() for r in recs})

    def time_outside_safe_s(self, agent: str = "asv") -> float:
        """Time the other robot's tag spent outside Omega_S in ``agent``'s camera (s)."""
        dt = float(np.median(np.diff(self.times))) if len(self.times) > 1 else 0.0
        return float(np.sum(~self.tag_in_safe[agent][1:]) * dt)

    def summary(self) -> dict[str, Any]:
        """A JSON-ready record of the episode (the ``dogwalk evaluate --json`` schema)."""
        return {
            "policy": self.policy,
            "scenario": self.scenario,
            "seed": self.seed,
            "noise": self.noise,
            "outcome": self.outcome,
            "success": self.success,
            "time_s": round(self.time_s, 3),
            "asv_path_m": round(self.asv_path_m, 3),
            "auv_path_m": round(self.auv_path_m, 3),
            "min_clearance_m": None if not np.isfinite(self.min_clearance_m) else round(self.min_clearance_m, 3),
            "levels_used": self.levels_used,
            "time_outside_safe_s": round(self.time_outside_safe_s("asv"), 3),
            "reward": round(self.reward, 3),
        }


def rollout(
    policy: str | MultiAgentPolicy | Callable[[Any], MultiAgentPolicy],
    scenario: str | Scenario,
    seed: int = 0,
    sensor_noise: bool = False,
    max_steps: int | None = None,
    **env_kwargs: Any,
) -> EpisodeResult:
    """Run one episode and return its :class:`EpisodeResult`.

    Args:
        policy: A registered name, a :class:`MultiAgentPolicy`, or a factory ``env -> policy``.
        scenario: A built-in name, a YAML path or a :class:`Scenario`.
        seed: Seeds the env (noise, random tanks) and the policy.
        sensor_noise: Turn on sensor noise.
        max_steps: Step cap (default: the scenario's time limit / dt, plus one).
        **env_kwargs: Further ``dogwalk_env.parallel_env`` arguments.
    """
    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=sensor_noise, **env_kwargs)
    if isinstance(policy, str):
        pol = make_policy(policy, env)
    elif isinstance(policy, MultiAgentPolicy):
        pol = policy
    else:
        pol = policy(env)
    obs, infos = env.reset(seed=seed)
    pol.reset(seed)
    cap = max_steps if max_steps is not None else int(np.ceil(env.scenario.time_limit / env.config.dt)) + 1
    times, asv, auv, clear = [0.0], [infos["asv"]["true_pose"]], [infos["auv"]["true_pose"]], [infos["auv"]["clearance"]]
    seen = {a: [infos[a]["tag_in_safe_area"]] for a in env.possible_agents}
    observations = {a: [obs[a]] for a in env.possible_agents}
    records: dict[str, list[ControllerRecord]] = {a: [] for a in env.possible_agents}
    total = 0.0
    outcome = "timeout"
    for _ in range(cap):
        actions = pol.act(obs)
        for a, rec in pol.records().items():
            records[a].append(rec)
        obs, rewards, _, _, infos = env.step(actions)
        total += rewards["asv"]
        times.append(infos["asv"]["time"])
        asv.append(infos["asv"]["true_pose"])
        auv.append(infos["auv"]["true_pose"])
        clear.append(infos["auv"]["clearance"])
        for a in env.possible_agents:
            seen[a].append(infos[a]["tag_in_safe_area"])
            observations[a].append(obs[a])
        if not env.agents:
            outcome = infos["asv"]["outcome"]
            break
    return EpisodeResult(
        policy=pol.name,
        scenario=env.scenario.name,
        seed=seed,
        noise=sensor_noise,
        outcome=outcome,
        time_s=float(times[-1]),
        times=np.array(times),
        asv_poses=np.array(asv),
        auv_poses=np.array(auv),
        observations={a: np.array(v) for a, v in observations.items()},
        records=records,
        clearance=np.array(clear),
        tag_in_safe={a: np.array(v, dtype=bool) for a, v in seen.items()},
        reward=total,
        fields={a: dict(env.observation_fields(a)) for a in env.possible_agents},
    )
