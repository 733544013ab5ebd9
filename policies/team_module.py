"""The RLlib module of one learned robot: a Gaussian actor on its own observation and a PPO critic.

:class:`TeamPPOModule` is an RLlib (new API stack) ``TorchRLModule`` with RLlib's ``ValueFunctionAPI``
(what PPO's learner needs) and ``InferenceOnlyAPI`` (an inference-only copy is the actor alone; the
env runners here hold the full module, critic included, and call only its actor to act).
Both team algorithms of :mod:`dogwalk_baselines.rllib` use it, so they differ in one thing only, the
critic's input (``model_config["critic"]``):

- ``"local"`` (IPPO): the critic reads the robot's own observation, like the actor.
- ``"central"`` (MAPPO): the observation is ``Dict(obs=own, state=global)``; the critic reads both (the
  "agent-specific global state" of Yu et al. 2022, MAPPO). The actor reads ``obs`` only, whatever
  ``state`` holds (``tests/baselines/test_rllib.py`` checks it), so acting never reads the ground truth:
  only the learner's critic does.

It lives on the policies floor because loading a trained team (:mod:`dogwalk_policies.learned_team`)
rebuilds this class from the checkpoint; training (a floor above) only configures it. Needs torch and
``ray[rllib]``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis import InferenceOnlyAPI, ValueFunctionAPI
from ray.rllib.core.rl_module.torch import TorchRLModule
from torch import nn

#: The critic inputs: the own observation (IPPO) or it and the global state (MAPPO).
CRITICS = ("local", "central")
#: Default model_config.
DEFAULTS: dict[str, Any] = {"hidden": (64, 64), "critic": "local", "log_std_init": -0.5}


def _mlp(sizes: list[int], out: int, out_gain: float) -> nn.Sequential:
    """tanh MLP with orthogonal init (gain sqrt 2 inside, ``out_gain`` on the last layer), as SB3's PPO."""
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        lin = nn.Linear(a, b)
        nn.init.orthogonal_(lin.weight, gain=float(np.sqrt(2.0)))
        nn.init.zeros_(lin.bias)
        layers += [lin, nn.Tanh()]
    last = nn.Linear(sizes[-1], out)
    nn.init.orthogonal_(last.weight, gain=out_gain)
    nn.init.zeros_(last.bias)
    return nn.Sequential(*layers, last)


def own_space(observation_space: gym.Space) -> gym.spaces.Box:
    """The actor's input space: the Box itself, or the ``obs`` entry of a ``Dict(obs, state)``."""
    if isinstance(observation_space, gym.spaces.Dict):
        return observation_space["obs"]
    return observation_space


class TeamPPOModule(TorchRLModule, ValueFunctionAPI, InferenceOnlyAPI):
    """Actor: tanh MLP -> mean, a learned state-independent log std (action_dist_inputs = [mean, log_std]
    for RLlib's ``TorchDiagGaussian``). Critic: tanh MLP -> V, on the input ``model_config["critic"]``
    names. ``model_config``: ``hidden`` (layer sizes), ``critic``, ``log_std_init``."""

    def setup(self) -> None:
        cfg = {**DEFAULTS, **(self.model_config or {})}
        if cfg["critic"] not in CRITICS:
            raise ValueError(f"model_config['critic'] must be one of {CRITICS}, got {cfg['critic']!r}")
        self.critic_kind: str = cfg["critic"]
        central = isinstance(self.observation_space, gym.spaces.Dict)
        if central != (self.critic_kind == "central"):
            raise ValueError("a central critic needs a Dict(obs, state) observation space, a local one a Box; got "
                             f"critic {self.critic_kind!r} with {type(self.observation_space).__name__}")
        hidden = [int(h) for h in cfg["hidden"]]
        obs_dim = int(own_space(self.observation_space).shape[0])
        act_dim = int(self.action_space.shape[0])
        self.pi = _mlp([obs_dim, *hidden], act_dim, 0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(cfg["log_std_init"])))
        if not self.inference_only:
            critic_dim = obs_dim + (int(self.observation_space["state"].shape[0]) if central else 0)
            self.vf = _mlp([critic_dim, *hidden], 1, 1.0)

    @staticmethod
    def actor_input(batch: dict[str, Any]) -> torch.Tensor:
        """The actor's input: the own observation only (the ``obs`` entry of a dict observation)."""
        obs = batch[Columns.OBS]
        return obs["obs"] if isinstance(obs, dict) else obs

    def _forward(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        mean = self.pi(self.actor_input(batch))
        return {Columns.ACTION_DIST_INPUTS: torch.cat([mean, self.log_std.expand_as(mean)], dim=-1)}

    def compute_values(self, batch: dict[str, Any], embeddings: Any = None) -> torch.Tensor:
        obs = batch[Columns.OBS]
        x = torch.cat([obs["obs"], obs["state"]], dim=-1) if self.critic_kind == "central" else obs
        return self.vf(x).squeeze(-1)

    def get_non_inference_attributes(self) -> list[str]:
        return ["vf"]

    def act_deterministic(self, obs: np.ndarray) -> np.ndarray:
        """The mean action (clipped to the Box [-1, 1]) for own observations ``[B, obs_dim]`` (normalised)."""
        with torch.no_grad():
            mean = self.pi(torch.as_tensor(np.asarray(obs, dtype=np.float32)))
        return np.clip(mean.numpy(), -1.0, 1.0).astype(np.float32)
