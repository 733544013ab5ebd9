"""``dogwalk_v0``: the environment under its PettingZoo name (``metadata["name"]``), laid out as PettingZoo's
own environment modules are::

    from dogwalk_env import dogwalk_v0

    par = dogwalk_v0.parallel_env(scenario="case2")   # ParallelEnv: both robots act at once
    aec = dogwalk_v0.env(scenario="case2")            # AECEnv: asv, then auv, each step(action) in turn
    raw = dogwalk_v0.raw_env(scenario="case2")        # the same AECEnv without the default wrapper

Every function takes the arguments of :func:`dogwalk_env.parallel_env` (``help(dogwalk_env.parallel_env)``
is the manual: arguments, the ``EnvConfig`` overrides, where observations, actions and rewards are
documented). ``dogwalk_env.parallel_env`` and ``dogwalk_env.env`` are the same environments.

The AEC view checks each agent's action when it is given, with the ValueError the ParallelEnv raises
(naming the agent and the element), and keeps nothing it rejected: after a rejected action it is still
that agent's turn and nothing has changed. (PettingZoo's plain ``parallel_to_aec`` buffers the first
agent's action unchecked, so one bad ``asv`` action made every later ``auv`` step raise until ``reset``.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from dogwalk_env.env import AGENTS, DogWalkParallelEnv

__all__ = ["DogWalkAECEnv", "check_action", "env", "parallel_env", "raw_env"]


def check_action(par_env: DogWalkParallelEnv, agent: str, action: Any) -> None:
    """Raise the ValueError that ``par_env.step`` would raise for this one agent's action (not numeric,
    wrong shape, not finite); change nothing. Values outside [-1, 1] are accepted (the env clips them).

    The check is the env's own (its action decoding, with a zero action for the other agent), so the
    messages are the same word for word.
    """
    actions = {a: np.zeros(par_env.action_space(a).shape, np.float32) for a in AGENTS}
    actions[agent] = action
    par_env._decode_actions(actions)  # validates and clips into a fresh array; no state is touched


class DogWalkAECEnv(parallel_to_aec_wrapper):
    """PettingZoo's AEC view of a :class:`DogWalkParallelEnv` (``parallel_to_aec``) that rejects a bad action
    when it is given: :func:`check_action` runs before the action is buffered, so a rejected action leaves
    the turn, the buffer and the simulation as they were (the ParallelEnv's own "a rejected action changes
    nothing"). Agents act in the order ``asv``, ``auv``; the simulation steps when the ``auv`` acts."""

    def __init__(self, par_env: DogWalkParallelEnv) -> None:
        if not isinstance(par_env, DogWalkParallelEnv):
            raise TypeError(f"DogWalkAECEnv wraps a DogWalkParallelEnv, got {type(par_env).__name__}")
        super().__init__(par_env)

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if not (self.terminations[agent] or self.truncations[agent]):
            check_action(self.env, agent, action)
        elif action is not None:  # PettingZoo's rule for a dead step; its wrapper's bare assert would fire after
            # it had dropped the buffered action, and not at all under python -O
            raise ValueError(f"agent {agent!r} is done (terminated or truncated): the only valid action is None, "
                             f"got {type(action).__name__}")
        super().step(action)


def parallel_env(**kwargs: Any) -> DogWalkParallelEnv:
    """The PettingZoo ``ParallelEnv``; the arguments and the manual: ``help(dogwalk_env.parallel_env)``."""
    return DogWalkParallelEnv(**kwargs)


def raw_env(**kwargs: Any) -> DogWalkAECEnv:
    """The AEC env without PettingZoo's default wrapper (PettingZoo's ``raw_env`` convention); the
    arguments are those of :func:`dogwalk_env.parallel_env`."""
    return DogWalkAECEnv(parallel_env(**kwargs))


def env(**kwargs: Any) -> OrderEnforcingWrapper:
    """The AEC env as PettingZoo users get it: :func:`raw_env` in ``OrderEnforcingWrapper`` (which, e.g.,
    refuses ``step`` before ``reset``); the arguments are those of :func:`dogwalk_env.parallel_env`."""
    return OrderEnforcingWrapper(raw_env(**kwargs))
