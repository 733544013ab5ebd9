"""A stable-baselines3 ``VecEnv`` over :class:`dogwalk_env.batched.BatchedDogWalkEnv` for one learner.

One agent ("asv" or "auv") learns; the other is driven by a batched ``partner`` callable mapping the
partner's observations ``[N, obs_dim]`` to its actions ``[N, act_dim]`` (default: zero actions; the
batched scripted dog-walking controller plugs in here). Both run on the same N tanks in one compiled
call per step::

    from stable_baselines3 import PPO
    from dogwalk_env.vec_env import DogWalkVecEnv
    venv = DogWalkVecEnv(64, learner="auv", scenario="random", sensor_noise=True, seed=0)
    PPO("MlpPolicy", venv, n_steps=64).learn(10_000)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import numba
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvStepReturn,
)

from dogwalk_env.batched import BatchedDogWalkEnv
from dogwalk_env.env import AGENTS

Partner = Callable[[np.ndarray], np.ndarray]


def use_workqueue_beside_torch() -> None:
    """Select numba's workqueue threading layer, unless a layer was chosen (NUMBA_THREADING_LAYER, numba's
    config file or ``numba.config.THREADING_LAYER`` set in code).

    SB3 trains with torch in the same process. torch bundles its own libgomp; numba's default layer
    loads the system's, so the process runs two OpenMP runtimes whose threads spin-wait after each
    parallel region and compete for the same cores (or, when numba's loads first, torch runs on the
    system's, same soname). Measured here (2 cores, PPO, 8 tanks): workqueue 11,800-13,600 timesteps/s,
    OpenMP 6,700. It has no effect once numba's threads have started (a batched env stepped earlier in
    the process). The workqueue layer does not take parallel kernels launched from several Python
    threads at once; step each env from one thread (as SB3 does), or choose another layer.
    """
    if numba.config.THREADING_LAYER == "default" and "NUMBA_THREADING_LAYER" not in os.environ:
        numba.config.THREADING_LAYER = "workqueue"


def zero_partner(act_dim: int) -> Partner:
    """A partner that always commands zero (holds still under the velocity autopilot)."""

    def act(obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], act_dim), dtype=np.float32)

    return act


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
        partner: Callable ``obs [N, partner_obs_dim] -> actions [N, partner_act_dim]``; None = zeros.
        **env_kwargs: Passed to :class:`BatchedDogWalkEnv` (scenario, control, sensor_noise, seed, ...).
    """

    def __init__(self, n_envs: int, learner: str = "auv", partner: Partner | None = None, **env_kwargs: Any) -> None:
        if learner not in AGENTS:
            raise ValueError(f"learner must be one of {list(AGENTS)}, got {learner!r}")
        if "auto_reset" in env_kwargs:
            raise TypeError("DogWalkVecEnv always auto-resets finished tanks (SB3's VecEnv convention); "
                            "do not pass auto_reset")
        use_workqueue_beside_torch()
        self.batched = BatchedDogWalkEnv(n_envs, **env_kwargs)
        self.learner = learner
        self.partner_agent = AGENTS[1 - AGENTS.index(learner)]
        partner_dim = self.batched.action_space(self.partner_agent).shape[0]
        self.partner = partner if partner is not None else zero_partner(partner_dim)
        self.render_mode = None
        super().__init__(n_envs, self.batched.observation_space(learner), self.batched.action_space(learner))
        self._batch_seed: int | None = None
        self._actions: np.ndarray | None = None
        self._partner_obs: np.ndarray | None = None

    # ---------------------------------------------------------------------------------------- core
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next ``reset()`` (one batch seed; tank i draws from its own child seed)."""
        self._batch_seed = seed
        return [seed] * self.num_envs

    def reset(self) -> np.ndarray:
        obs, _ = self.batched.reset(seed=self._batch_seed)
        self._batch_seed = None
        self._partner_obs = obs[self.partner_agent]
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs[self.learner].copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None or self._partner_obs is None:
            raise RuntimeError("step_wait() called before reset() and step_async()")
        act = self._actions.reshape(self.num_envs, -1)
        partner_act = np.asarray(self.partner(self._partner_obs))
        obs, rewards, term, trunc, infos = self.batched.step({self.learner: act, self.partner_agent: partner_act})
        self._actions = None
        self._partner_obs = obs[self.partner_agent]
        done = term[self.learner] | trunc[self.learner]
        info_list: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            final = infos["final_obs"][self.learner]
            names = BatchedDogWalkEnv.outcome_names(infos["final_info"]["outcome"])
            for i in np.flatnonzero(done):
                info_list[i]["terminal_observation"] = final[i].copy()
                info_list[i]["TimeLimit.truncated"] = bool(trunc[self.learner][i] and not term[self.learner][i])
                info_list[i]["outcome"] = names[i]
        return obs[self.learner].copy(), rewards[self.learner].astype(np.float32), done, info_list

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
        """The batched env's attribute, once per requested index (the tanks share one object)."""
        if attr_name == "render_mode":
            return [None for _ in self._indices(indices)]
        value = getattr(self.batched, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.batched, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        result = getattr(self.batched, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]
