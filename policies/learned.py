"""Learned agents as policies: an SB3 model for one robot, paired with a scripted partner.

:func:`load_model` reads a trained ``model.zip`` and the ``config.json`` beside it (the learning agent,
the algorithm and the partner it trained with); :func:`learned_spec` makes it a :class:`PolicySpec` with
the partner's controller for the other robot, so a trained model appears in ``dogwalk evaluate`` beside
the scripted controllers. :func:`normalize_observation` is the one observation scaling used in training
(:mod:`dogwalk_baselines.rl`) and at inference here. torch and stable-baselines3 come with the ``rl`` extra.
"""

from __future__ import annotations

import functools
import importlib.util
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dogwalk_policies.base import Controller, ControllerRecord, MultiAgentPolicy
from dogwalk_policies.spec import PolicySpec

#: Install hint for the learning extras (from a checkout; the CPU build of torch first).
RL_HINT = "pip install torch==2.13.0 && pip install -e \".[rl]\" (from the repository's folder)"
#: SB3 algorithms a model can be trained or loaded with.
ALGORITHMS = ("ppo", "sac")


def normalize_observation(raw: np.ndarray, low: np.ndarray, span: np.ndarray) -> np.ndarray:
    """Map an observation (one row or ``[N, dim]``) from its Box bounds ``[low, low + span]`` to [-1, 1]
    (float32). The bounds are finite: every reading saturates like its sensor."""
    return np.clip(2.0 * (raw - low) / span - 1.0, -1.0, 1.0).astype(np.float32)


def require_rl() -> None:
    """Raise a one-line ImportError naming the install command when the ``rl`` extra is missing."""
    missing = [m for m in ("torch", "stable_baselines3") if importlib.util.find_spec(m) is None]
    if missing:
        raise ImportError(f"{' and '.join(missing)} not installed: learned policies need the rl extra: {RL_HINT}")


def algo_class(algo: str) -> Any:
    """The stable-baselines3 class of ``algo`` (``"ppo"`` or ``"sac"``)."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {ALGORITHMS}, got {algo!r}")
    require_rl()
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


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


@dataclass(frozen=True)
class LearnedModel:
    """A loaded model and what its training config says about it."""

    label: str
    agent: str
    partner: str
    model: Any


@functools.lru_cache(maxsize=8)
def load_model(name_or_path: str) -> LearnedModel:
    """Load a shipped name or a ``model.zip`` path once (later calls share the read-only model)."""
    path = resolve(name_or_path)
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    config = load_config(path)
    model = algo_class(config["algo"]).load(path, device="cpu")
    label = name_or_path if name_or_path in SHIPPED else f"learned:{path}"
    return LearnedModel(label=label, agent=config["agent"], partner=config["partner"], model=model)


def learned_spec(model: LearnedModel, partner: PolicySpec) -> PolicySpec:
    """The learned robot with ``partner``'s controller for the other one. Its batched form runs one
    copy per tank (:class:`~dogwalk_policies.spec.PerTankPolicy`), so a batch acts as single episodes do."""

    def single(env: Any) -> MultiAgentPolicy:
        agent = model.agent
        space = env.observation_space(agent)
        learner = LearnedController(agent, env.observation_fields(agent), env.config.dt, model.model,
                                    space.low, space.high)
        other = [a for a in env.possible_agents if a != agent][0]
        return MultiAgentPolicy({agent: learner, other: partner.make(env).controllers[other]}, name=model.label)

    return PolicySpec(model.label, single, description=f"learned {model.agent} with the {partner.name} partner")
