"""Learned agents as policies: an SB3 model for one robot, the scripted partner from its config.

``make_learned(path)`` returns a factory ``env -> MultiAgentPolicy`` so a trained model appears in
``dogwalk evaluate`` beside the scripted controllers. The learner's observation is normalised exactly as
in training (:class:`dogwalk_env.single_agent.SingleAgentEnv`: Box bounds to [-1, 1]).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from dogwalk_env.single_agent import normalize_observation
from policies.base import Controller, ControllerRecord, MultiAgentPolicy

#: The trained AUV shipped with the package (see docs/learned_auv.md).
SHIPPED: dict[str, Path] = {"learned_auv": Path(__file__).parent / "learned_auv" / "model.zip"}


class LearnedController(Controller):
    """Acts with a stable-baselines3 model on this agent's own (normalised) observation.

    Args:
        agent, fields, dt: As :class:`Controller`.
        model: A loaded SB3 model (``predict(obs, deterministic=True)``).
        low, high: The agent's observation-space bounds, for the training-time normalisation.
    """

    def __init__(self, agent: str, fields: Mapping[str, slice], dt: float, model: Any,
                 low: np.ndarray, high: np.ndarray) -> None:
        super().__init__(agent, fields, dt)
        self.model = model
        self._lo = np.asarray(low, dtype=np.float64)
        self._span = np.asarray(high, dtype=np.float64) - self._lo

    def __deepcopy__(self, memo: dict) -> LearnedController:
        # The model is read-only at inference; share it instead of copying the torch module.
        return LearnedController(self.agent, self.fields, self.dt, self.model, self._lo, self._lo + self._span)

    def reset(self, seed: int | None = None) -> None:
        self.record = ControllerRecord()

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = normalize_observation(observation, self._lo, self._span)
        action, _ = self.model.predict(obs, deterministic=True)
        detected = self.read(observation, "tag_detected")[0] > 0.5
        self.record = ControllerRecord(zone="safe" if detected else "lost")
        return np.asarray(action, dtype=np.float32)


def resolve(name_or_path: str) -> Path:
    """A shipped name (``learned_auv``) or a model path -> the model file."""
    if name_or_path in SHIPPED:
        return SHIPPED[name_or_path]
    return Path(name_or_path)


def load_config(model_path: Path) -> dict[str, Any]:
    """The ``config.json`` saved beside (or one level above) a model file."""
    for candidate in (model_path.parent / "config.json", model_path.parent.parent / "config.json"):
        if candidate.exists():
            return json.loads(candidate.read_text())
    raise FileNotFoundError(f"no config.json beside {model_path}: it records the agent, algorithm and partner")


@functools.lru_cache(maxsize=8)
def make_learned(name_or_path: str) -> Callable[[Any], MultiAgentPolicy]:
    """Factory for a learned policy from a shipped name or a ``model.zip`` path (loaded once)."""
    from baselines.rl import _algo_class, require_rl
    from policies.registry import make_policy

    require_rl()
    path = resolve(name_or_path)
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    config = load_config(path)
    model = _algo_class(config["algo"]).load(path, device="cpu")
    agent, partner = config["agent"], config["partner"]

    def factory(env: Any) -> MultiAgentPolicy:
        space = env.observation_space(agent)
        learner = LearnedController(agent, env.observation_fields(agent), env.config.dt, model, space.low, space.high)
        other = [a for a in env.possible_agents if a != agent][0]
        scripted = make_policy(partner, env).controllers[other]
        label = name_or_path if name_or_path in SHIPPED else f"learned:{path}"
        return MultiAgentPolicy({agent: learner, other: scripted}, name=label)

    return factory


def make_learned_auv(env: Any) -> MultiAgentPolicy:
    """The shipped trained AUV with its scripted partner (registered as ``learned_auv``)."""
    return make_learned("learned_auv")(env)
