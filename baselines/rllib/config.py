"""RLlib's PPO configured for the two robots: IPPO (local critics) and MAPPO (centralised critics).

:func:`ppo_config` returns an RLlib ``PPOConfig`` (new API stack) with one
:class:`~dogwalk_policies.team_module.TeamPPOModule` per robot (modules ``asv`` and ``auv``, agents
mapped to the module of their name), sampled by
:class:`~dogwalk_baselines.rllib.env_runner.BatchedEnvRunner` (``n_envs`` tanks per runner) or, with
``runner="stock"``, by RLlib's own ``MultiAgentEnvRunner`` on one-tank
:class:`~dogwalk_baselines.rllib.env.DogWalkMultiAgentEnv`s (the slow reference path). The two
algorithms share everything but the critic's input (the env's global state for MAPPO).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from dogwalk_baselines.rllib.env import BatchedDogWalkVectorEnv, DogWalkMultiAgentEnv
from dogwalk_baselines.rllib.env_runner import BatchedEnvRunner
from dogwalk_env.env import AGENTS
from dogwalk_policies.team_module import TeamPPOModule

#: The team algorithms: the critic each robot's module gets.
ALGOS: dict[str, str] = {"ippo": "local", "mappo": "central"}
#: Env runners: the batched one (default) or RLlib's stock multi-agent runner.
RUNNERS = ("batched", "stock")


def agent_to_module(agent_id: str, *args: Any, **kwargs: Any) -> str:
    """Each robot trains its own module, named as the agent."""
    return agent_id


class OrderedPPOLearner(PPOTorchLearner):
    """RLlib's torch PPO learner, with the train batch's modules in a fixed order (``asv``, ``auv``).

    RLlib builds the batch's module dict in an order that follows Python's string hashing, and its
    minibatch iterator shuffles each module's batch from numpy's global generator in that order: the two
    modules' draws swapped with ``PYTHONHASHSEED``, so a seeded run gave one of two results."""

    def _make_batch_if_necessary(self, training_data: Any) -> Any:
        batch = super()._make_batch_if_necessary(training_data)
        if batch is not None:
            batch.policy_batches = {m: batch.policy_batches[m] for m in sorted(batch.policy_batches)}
        return batch


def train_batch_size(runners: int, n_envs: int, fragment: int) -> int:
    """Env steps per PPO update: each runner's (one in the driver without remote runners) tanks x fragment."""
    return max(runners, 1) * n_envs * fragment


def env_config(algo: str, scenario: str = "random", n_obstacles: tuple[int, int] = (1, 1),
               sensor_noise: bool = False) -> dict[str, Any]:
    """The ``env_config`` of a run: the engine's keywords and ``global_state`` for MAPPO."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {sorted(ALGOS)}, got {algo!r}")
    cfg: dict[str, Any] = {"scenario": scenario, "sensor_noise": bool(sensor_noise),
                           "global_state": ALGOS[algo] == "central"}
    if scenario == "random":
        cfg["random_obstacles"] = tuple(int(k) for k in n_obstacles)
    return cfg


def module_specs(algo: str, env_cfg: Mapping[str, Any], hidden: tuple[int, ...] = (64, 64)) -> MultiRLModuleSpec:
    """One :class:`TeamPPOModule` per robot, with the robot's own spaces."""
    proto = BatchedDogWalkVectorEnv(1, **dict(env_cfg))
    return MultiRLModuleSpec(rl_module_specs={
        a: RLModuleSpec(module_class=TeamPPOModule, observation_space=proto.single_observation_spaces[a],
                        action_space=proto.single_action_spaces[a],
                        model_config={"critic": ALGOS[algo], "hidden": list(hidden)})
        for a in AGENTS})


def ppo_config(algo: str, env_cfg: Mapping[str, Any], *, n_envs: int = 64, runners: int = 0,
               fragment: int = 128, minibatch: int = 1024, epochs: int = 5, lr: float = 3e-4,
               gamma: float = 0.99, lambda_: float = 0.95, hidden: tuple[int, ...] = (64, 64),
               seed: int | None = 0, runner: str = "batched") -> PPOConfig:
    """PPO for both robots.

    Args:
        algo: ``"ippo"`` or ``"mappo"``.
        env_cfg: :func:`env_config`'s dict.
        n_envs: Tanks per env runner (one-tank envs per runner with ``runner="stock"``).
        runners: Remote env runners (0: sample in the driver).
        fragment: Steps per tank per ``sample()``; a train batch is ``max(runners, 1) * n_envs * fragment``.
        minibatch, epochs, lr, gamma, lambda_: PPO's (RLlib's meanings).
        hidden: Layer sizes of the actor and the critic.
        seed: RLlib's seed (runner k's env and torch get ``seed + k``).
        runner: ``"batched"`` or ``"stock"``.
    """
    if runner not in RUNNERS:
        raise ValueError(f"runner must be one of {RUNNERS}, got {runner!r}")
    batch = train_batch_size(runners, n_envs, fragment)
    cfg = (
        PPOConfig()
        .environment(DogWalkMultiAgentEnv, env_config=dict(env_cfg), disable_env_checking=True)
        .env_runners(num_env_runners=runners, num_envs_per_env_runner=n_envs, rollout_fragment_length=fragment,
                     num_cpus_per_env_runner=1, **({"env_runner_cls": BatchedEnvRunner} if runner == "batched" else {}))
        # A list: a set's order follows PYTHONHASHSEED, and RLlib builds (and seeds) the modules in this order.
        .multi_agent(policies=list(AGENTS), policy_mapping_fn=agent_to_module)
        .rl_module(rl_module_spec=module_specs(algo, env_cfg, hidden))
        .training(train_batch_size_per_learner=batch, minibatch_size=min(minibatch, batch), num_epochs=epochs,
                  lr=lr, gamma=gamma, lambda_=lambda_)
        .learners(learner_class=OrderedPPOLearner)
        .reporting(metrics_num_episodes_for_smoothing=100)
        .debugging(seed=seed)
    )
    return cfg
