"""Named policies: ``make_policy("dog_walking", env)`` builds a fresh :class:`MultiAgentPolicy`.

Factories receive the env only to read static metadata (observation field maps, the control step and
the action sizes); they never see its state.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from policies.base import MultiAgentPolicy, RandomController

PolicyFactory = Callable[[Any], MultiAgentPolicy]

# name -> "module:function" (imported on first use) or a factory.
_REGISTRY: dict[str, str | PolicyFactory] = {
    "dog_walking": "policies.dog_walking:make_dog_walking",
    "ibvs": "baselines.ibvs:make_ibvs",
    "random": "policies.registry:make_random",
}


def make_random(env: Any) -> MultiAgentPolicy:
    """Uniform random actions for both agents."""
    return MultiAgentPolicy(
        {a: RandomController(a, env.observation_fields(a), env.config.dt, env.action_space(a).shape[0])
         for a in env.possible_agents},
        name="random",
    )


def register(name: str, factory: str | PolicyFactory) -> None:
    """Add a policy under ``name`` (a factory ``env -> MultiAgentPolicy`` or ``"module:function"``)."""
    _REGISTRY[name] = factory


def policy_names() -> list[str]:
    """The registered policy names."""
    return sorted(_REGISTRY)


def make_policy(name: str, env: Any) -> MultiAgentPolicy:
    """A fresh policy for ``env``. Unknown names raise ``KeyError`` listing the known ones."""
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown policy {name!r}; known policies: {', '.join(policy_names())}") from None
    if isinstance(factory, str):
        module, func = factory.split(":")
        factory = getattr(importlib.import_module(module), func)
    return factory(env)
