"""dogwalk_env: fully distributed cooperative underwater obstacle avoidance as a PettingZoo environment.

A MallARD surface robot (the walker) guides a BlueROV2 underwater robot (the dog) through a cluttered
tank with no communication and no underwater localisation (Yao, Marjanovic, Watson: "Fully Distributed
Cooperative Multi-agent Underwater Obstacle Avoidance"). Quick start::

    import dogwalk_env
    env = dogwalk_env.parallel_env(scenario="case2")
    obs, infos = env.reset(seed=0)
"""

from __future__ import annotations

from typing import Any

from dogwalk_env._jit_cache import package_cache

with package_cache():  # compiled kernels are cached per source version (see _jit_cache)
    from dogwalk_env import batched, core, geometry, physics, sensors  # noqa: F401  (compile-cached modules)
    from dogwalk_env.config import EnvConfig
    from dogwalk_env.env import AGENTS, OUTCOMES, DogWalkParallelEnv, PhysicsError
from dogwalk_env.scenarios import Scenario, ScenarioError

__version__ = "0.1.0"

__all__ = [
    "AGENTS",
    "OUTCOMES",
    "DogWalkParallelEnv",
    "EnvConfig",
    "PhysicsError",
    "Scenario",
    "ScenarioError",
    "env",
    "parallel_env",
]


def parallel_env(
    scenario: str | Scenario = "case1",
    control: str = "velocity",
    sensor_noise: bool = False,
    terminate_on_formation_break: bool = True,
    render_mode: str | None = None,
    **overrides: Any,
) -> DogWalkParallelEnv:
    """The environment as a PettingZoo ``ParallelEnv`` (see :class:`DogWalkParallelEnv`)."""
    return DogWalkParallelEnv(
        scenario=scenario,
        control=control,
        sensor_noise=sensor_noise,
        terminate_on_formation_break=terminate_on_formation_break,
        render_mode=render_mode,
        **overrides,
    )


def env(**kwargs: Any) -> Any:
    """The environment as a PettingZoo AEC env (``parallel_to_aec`` of :func:`parallel_env`)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(**kwargs))
