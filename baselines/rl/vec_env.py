"""A stable-baselines3 ``VecEnv`` over :class:`dogwalk_env.batched.BatchedDogWalkEnv` for one learner.

One agent ("asv" or "auv") learns; the other is driven by a ``partner`` policy in its batched form
(default: the dog walking controllers, :data:`dogwalk_policies.dog_walking.DOG_WALKING`), whose per-tank
state (timers, lambda) is reset in every tank that auto-resets. Both run on the same N tanks in one
compiled call per step. Observations are normalised to [-1, 1] exactly as learned policies read them at
inference (:func:`dogwalk_policies.learned.normalize_observation`)::

    from stable_baselines3 import PPO
    from dogwalk_baselines.rl.vec_env import DogWalkVecEnv
    venv = DogWalkVecEnv(64, learner="auv", scenario="random", sensor_noise=True, seed=0)
    PPO("MlpPolicy", venv, n_steps=64).learn(10_000)

This is the training path of ``dogwalk train`` (3.5x the throughput of a SubprocVecEnv of single envs,
benchmarks/README.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvStepReturn,
)

from dogwalk_env.batched import BATCHED_PARAMETERS, BatchedDogWalkEnv
from dogwalk_env.checks import check_flag
from dogwalk_env.env import AGENTS, check_keywords, check_seed
from dogwalk_policies.dog_walking import DOG_WALKING
from dogwalk_policies.learned import normalize_observation
from dogwalk_policies.spec import PolicySpec


class DogWalkVecEnv(VecEnv):
    """SB3 ``VecEnv`` of N batched tanks for one learning agent (SB3 conventions throughout).

    ``reset()`` returns the learner's observations only; ``step_wait()`` returns (obs, rewards float32
    [N], dones bool [N], infos list of N dicts). A finished tank is auto-reset: its obs row is the new
    episode's first observation, its info holds ``terminal_observation`` (the last one of the finished
    episode), ``TimeLimit.truncated`` (True when it ended on the time limit) and ``outcome``.
    ``seed(s)`` makes the next ``reset()`` seed the batch with ``s`` (tank i: ``batched.tank_seed(s, i)``).

    Args:
        n_envs: Number of tanks.
        learner: ``"asv"`` or ``"auv"``.
        partner: The other robot's policy (its batched form drives the partner in every tank); None
            commands zero (the partner holds still under the velocity autopilot).
        normalize_observations: Scale the learner's observations from their Box bounds to [-1, 1]
            (the observation space is then ``Box(-1, 1)``), as learned policies read them.
        **env_kwargs: Passed to :class:`BatchedDogWalkEnv` (scenario, control, sensor_noise, seed, ...).
    """

    def __init__(self, n_envs: int, learner: str = "auv", partner: PolicySpec | None = DOG_WALKING,
                 normalize_observations: bool = True, **env_kwargs: Any) -> None:
        if learner not in AGENTS:
            raise ValueError(f"learner must be one of {list(AGENTS)}, got {learner!r}")
        if "auto_reset" in env_kwargs:
            raise TypeError("DogWalkVecEnv always auto-resets finished tanks (SB3's VecEnv convention); "
                            "do not pass auto_reset")
        # render_mode goes on to the batched env, whose refusal says what to use instead.
        named = {k: v for k, v in env_kwargs.items() if k != "render_mode"}
        check_keywords("DogWalkVecEnv", named, ("learner", "partner", "normalize_observations",
                                                *(p for p in BATCHED_PARAMETERS if p != "auto_reset")))
        if partner is not None and not isinstance(partner, PolicySpec):
            raise TypeError(f"partner must be a PolicySpec (e.g. dogwalk.registry.get('ibvs')) or None, got {partner!r}")
        check_flag("normalize_observations", normalize_observations)
        self.batched = BatchedDogWalkEnv(n_envs, **env_kwargs)
        self.learner = learner
        self.partner_agent = AGENTS[1 - AGENTS.index(learner)]
        self.partner_spec = partner
        self.partner = partner.make_batched(self.batched, n_envs) if partner is not None else None
        self._partner_dim = self.batched.action_space(self.partner_agent).shape[0]
        self.normalize_observations = bool(normalize_observations)
        raw = self.batched.observation_space(learner)
        # Each tank from its own bounds ([N, dim] rows where the tanks differ in size), as SingleAgentEnv
        # and a learned policy in that tank's own env normalise it.
        lo, hi = self.batched.tank_observation_bounds(learner) if self.batched.tanks_differ else (raw.low, raw.high)
        self._lo = lo.astype(np.float64)
        self._span = (hi - lo).astype(np.float64)
        obs_space = spaces.Box(-1.0, 1.0, raw.shape, dtype=np.float32) if self.normalize_observations else raw
        self.render_mode = None
        super().__init__(n_envs, obs_space, self.batched.action_space(learner))
        self._batch_seed: int | None = None
        self._base_seed: int | None = env_kwargs.get("seed")  # the batch seed behind the partner seeds
        self._episodes = np.zeros(n_envs, dtype=np.int64)  # episodes begun per tank (partner seeds)
        self._actions: np.ndarray | None = None
        self._partner_obs: np.ndarray | None = None

    def _obs(self, raw: np.ndarray) -> np.ndarray:
        return normalize_observation(raw, self._lo, self._span) if self.normalize_observations else raw.copy()

    def _partner_seeds(self, tanks: np.ndarray) -> list[int]:
        """Partner seeds of the episodes starting in ``tanks`` (a random partner stays reproducible)."""
        base = 0 if self._base_seed is None else int(self._base_seed)
        seeds = [0] * self.num_envs
        for i in tanks:
            seeds[int(i)] = int(np.random.SeedSequence([base, int(i), int(self._episodes[i])]).generate_state(1)[0])
        return seeds

    def _partner_actions(self) -> np.ndarray:
        if self.partner is None:
            return np.zeros((self.num_envs, self._partner_dim), dtype=np.float32)
        return np.asarray(self.partner.act({self.partner_agent: self._partner_obs})[self.partner_agent])

    # ---------------------------------------------------------------------------------------- core
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next ``reset()`` (one batch seed; tank i draws from its own child seed)."""
        check_seed(seed)
        self._batch_seed = seed
        return [seed] * self.num_envs

    def reset(self) -> np.ndarray:
        if self._batch_seed is not None:
            self._base_seed = self._batch_seed
        obs, _ = self.batched.reset(seed=self._batch_seed)
        self._batch_seed = None
        self._episodes[:] = 0
        if self.partner is not None:
            self.partner.reset(seeds=self._partner_seeds(np.arange(self.num_envs)))
        self._partner_obs = obs[self.partner_agent]
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._obs(obs[self.learner])

    def step_async(self, actions: np.ndarray) -> None:
        # The batched env's own check (type, the exact [N, act_dim] shape: a transposed or flattened array
        # would mix tanks' actions, finiteness), here: step_wait's partner acts (and moves its timers and
        # draws) before the batched step would find a bad action.
        self._actions = self.batched.check_actions(self.learner, actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None or self._partner_obs is None:
            raise RuntimeError("step_wait() called before reset() and step_async()")
        actions = {self.learner: self._actions, self.partner_agent: self._partner_actions()}
        obs, rewards, term, trunc, infos = self.batched.step(actions)
        self._actions = None
        self._partner_obs = obs[self.partner_agent]
        done = term[self.learner] | trunc[self.learner]
        info_list: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            ended = np.flatnonzero(done)
            self._episodes[ended] += 1
            if self.partner is not None:  # the partner's timers and lambda start afresh in the new episodes
                self.partner.reset(done, seeds=self._partner_seeds(ended))
            final = self._obs(infos["final_obs"][self.learner])
            names = BatchedDogWalkEnv.outcome_names(infos["final_info"]["outcome"])
            for i in ended:
                info_list[i]["terminal_observation"] = final[i]
                info_list[i]["TimeLimit.truncated"] = bool(trunc[self.learner][i] and not term[self.learner][i])
                info_list[i]["outcome"] = names[i]
        return self._obs(obs[self.learner]), rewards[self.learner].astype(np.float32), done, info_list

    def close(self) -> None:
        self.batched.close()

    # ------------------------------------------------------------------- attribute passthrough
    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The batched env's attribute, once per requested index (the tanks share one object); the spaces
        are this VecEnv's (the learner's, normalised), as SB3's VecEnvs give each env's Space."""
        if attr_name == "render_mode":
            return [None for _ in self._indices(indices)]
        if attr_name in ("observation_space", "action_space"):
            value = getattr(self, attr_name)
        else:
            value = getattr(self.batched, attr_name)
        return [value for _ in self._indices(indices)]

    def _every_tank(self, call: str, indices: VecEnvIndices) -> None:
        """ValueError unless ``indices`` name every tank: they share one engine, so a change to some of
        them would reach them all."""
        if sorted(set(self._indices(indices))) != list(range(self.num_envs)):
            raise ValueError(f"DogWalkVecEnv.{call} acts on the batched env that all {self.num_envs} tanks share; "
                             f"pass indices=None (every tank), got {indices!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the batched env's attribute (for every tank: they share one object)."""
        self._every_tank("set_attr", indices)
        setattr(self.batched, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call the batched env's method once (for every tank: they share one object); its result per index."""
        self._every_tank("env_method", indices)
        result = getattr(self.batched, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]
