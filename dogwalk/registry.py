"""Named policies: ``make_policy("dog_walking", env)`` builds a fresh :class:`MultiAgentPolicy`.

Factories receive the env only to read static metadata (observation field maps, the control step and
the action sizes); they never see its state.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from collections.abc import Callable
from typing import Any

from policies.base import MultiAgentPolicy, RandomController

PolicyFactory = Callable[[Any], MultiAgentPolicy]

# name -> "module:function" (imported on first use) or a factory.
_REGISTRY: dict[str, str | PolicyFactory] = {
    "dog_walking": "policies.dog_walking:make_dog_walking",
    "ibvs": "baselines.ibvs:make_ibvs",
    "random": "policies.registry:make_random",
    "learned_auv": "policies.learned:make_learned_auv",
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
    """A fresh policy for ``env``: a registered name, or the path of a trained ``model.zip`` (paired with
    the scripted partner recorded in its config). Unknown names raise ``KeyError`` listing the known ones."""
    if name not in _REGISTRY and (name.endswith(".zip") or Path(name).is_file()):
        from policies.learned import make_learned

        return make_learned(name)(env)
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown policy {name!r}; known policies: {', '.join(policy_names())} "
                       "(or the path of a trained model.zip)") from None
    if isinstance(factory, str):
        module, func = factory.split(":")
        factory = getattr(importlib.import_module(module), func)
    return factory(env)
