"""Learned agents as policies: an SB3 model for one robot, paired with a scripted partner.

:func:`load_model` reads a trained ``model.zip`` and the ``config.json`` beside it (the learning agent,
the algorithm and the partner it trained with); :func:`learned_spec` makes it a :class:`PolicySpec` with
the partner's controller for the other robot, so a trained model appears in ``dogwalk evaluate`` beside
the scripted controllers. :func:`normalize_observation` is the one observation scaling used in training
(:mod:`dogwalk_baselines.rl`) and at inference here. A model reads the observation fields it was trained
on, by name (:data:`FIELDS_FILE` beside its ``config.json``; a model saved before that file existed: the
fields before ``tag_age``), so fields added later do not reach it. torch and stable-baselines3 come with
the ``rl`` extra.
"""

from __future__ import annotations

import functools
import importlib.util
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dogwalk_env.layout import AGENTS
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


#: Written beside a new model's config.json: {agent: [observation field names it was trained on]}.
FIELDS_FILE = "observation_fields.json"
#: The first observation field added after the first shipped models were trained (issue 11); a model
#: without FIELDS_FILE was trained on the fields before it.
FIRST_NEW_FIELD = "tag_age"


def trained_columns(fields: Mapping[str, slice], names: Sequence[str] | None) -> np.ndarray:
    """Indices into an env observation (``fields``: its ``observation_fields``) of the fields a model was
    trained on, in training order; ``names`` None: every field before :data:`FIRST_NEW_FIELD`."""
    order = list(fields)
    if names is None:
        names = order[: order.index(FIRST_NEW_FIELD)] if FIRST_NEW_FIELD in order else order
    missing = [n for n in names if n not in fields]
    if missing:
        raise ValueError(f"the model reads observation fields {missing} this env lacks; it has {order}")
    return np.concatenate([np.arange(fields[n].start, fields[n].stop) for n in names]).astype(np.intp)


def read_fields(model_path: Path) -> dict[str, list[str]] | None:
    """The :data:`FIELDS_FILE` beside (or one level above) a model file, None for older models."""
    for candidate in (model_path.parent / FIELDS_FILE, model_path.parent.parent / FIELDS_FILE):
        if candidate.exists():
            return json.loads(candidate.read_text())
    return None


#: The trained AUV shipped with the package (see docs/learned_auv.md).
SHIPPED: dict[str, Path] = {"learned_auv": Path(__file__).parent / "learned_auv" / "model.zip"}


class LearnedController(Controller):
    """Acts with a stable-baselines3 model on this agent's own (normalised) observation.

    Args:
        agent, fields, dt: As :class:`Controller`.
        model: A loaded SB3 model (``predict(obs, deterministic=True)``).
        low, high: The agent's observation-space bounds, for the training-time normalisation.
        columns: The observation entries the model reads (:func:`trained_columns`); None: all.
    """

    def __init__(self, agent: str, fields: Mapping[str, slice], dt: float, model: Any,
                 low: np.ndarray, high: np.ndarray, columns: np.ndarray | None = None) -> None:
        super().__init__(agent, fields, dt)
        self.model = model
        self._columns = np.arange(len(low)) if columns is None else np.asarray(columns, dtype=np.intp)
        self._lo = np.asarray(low, dtype=np.float64)[self._columns]
        self._span = np.asarray(high, dtype=np.float64)[self._columns] - self._lo
        want = getattr(getattr(model, "observation_space", None), "shape", None)
        if want is not None and tuple(want) != (len(self._columns),):
            raise ValueError(f"the {agent} model reads {want[0]} observation entries, the fields given have "
                             f"{len(self._columns)}")
        self._low, self._high = np.asarray(low), np.asarray(high)

    def __deepcopy__(self, memo: dict) -> LearnedController:
        # The model is read-only at inference; share it instead of copying the torch module.
        return LearnedController(self.agent, self.fields, self.dt, self.model, self._low, self._high, self._columns)

    def reset(self, seed: int | None = None) -> None:
        self.record = ControllerRecord()

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = normalize_observation(np.asarray(observation)[self._columns], self._lo, self._span)
        action, _ = self.model.predict(obs, deterministic=True)
        detected = self.read(observation, "tag_detected")[0] > 0.5
        self.record = ControllerRecord(zone="safe" if detected else "lost")
        return np.asarray(action, dtype=np.float32)


def resolve(name_or_path: str) -> Path:
    """A shipped name (``learned_auv``) or a model path -> the model file."""
    if name_or_path in SHIPPED:
        return SHIPPED[name_or_path]
    return Path(name_or_path)


def read_config(path: Path) -> Any:
    """A run's ``config.json`` parsed (any JSON value; the caller checks its fields); ValueError naming the
    file where it is not JSON text (UnicodeDecodeError is a ValueError)."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ValueError(f"{path} is not a training config (JSON: {exc})") from None


def load_config(model_path: Path) -> dict[str, Any]:
    """The ``config.json`` saved beside (or one level above) a model file."""
    for candidate in (model_path.parent / "config.json", model_path.parent.parent / "config.json"):
        if candidate.exists():
            config = read_config(candidate)
            missing = [k for k in ("algo", "agent", "partner") if not isinstance(config, dict)
                       or not isinstance(config.get(k), str)]
            if missing:
                raise ValueError(f"{candidate} is not a training config: it needs the string field(s) "
                                 f"{', '.join(missing)} (the algorithm, the learning robot, its partner)")
            for key, allowed in (("agent", AGENTS), ("algo", ALGORITHMS)):
                if config[key] not in allowed:
                    raise ValueError(f"{candidate}: {key} must be one of {', '.join(map(repr, allowed))}, "
                                     f"got {config[key]!r}")
            return config
    raise FileNotFoundError(f"no config.json beside {model_path}: it records the agent, algorithm and partner")


@dataclass(frozen=True)
class LearnedModel:
    """A loaded model and what its training config says about it."""

    label: str
    agent: str
    partner: str
    model: Any
    fields: Sequence[str] | None = None  # the observation fields it was trained on (None: before tag_age)


@functools.lru_cache(maxsize=8)
def load_model(name_or_path: str) -> LearnedModel:
    """Load a shipped name or a ``model.zip`` path once (later calls share the read-only model)."""
    path = resolve(name_or_path)
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    config = load_config(path)
    model = algo_class(config["algo"]).load(path, device="cpu")
    label = name_or_path if name_or_path in SHIPPED else f"learned:{path}"
    fields = read_fields(path)
    return LearnedModel(label=label, agent=config["agent"], partner=config["partner"], model=model,
                        fields=None if fields is None else tuple(fields[config["agent"]]))


def learned_spec(model: LearnedModel, partner: PolicySpec) -> PolicySpec:
    """The learned robot with ``partner``'s controller for the other one. Its batched form runs one
    copy per tank (:class:`~dogwalk_policies.spec.PerTankPolicy`), so a batch acts as single episodes do."""

    def single(env: Any) -> MultiAgentPolicy:
        agent = model.agent
        space = env.observation_space(agent)
        fields = env.observation_fields(agent)
        learner = LearnedController(agent, fields, env.config.dt, model.model, space.low, space.high,
                                    trained_columns(fields, model.fields))
        other = [a for a in env.possible_agents if a != agent][0]
        return MultiAgentPolicy({agent: learner, other: partner.make(env).controllers[other]}, name=model.label)

    return PolicySpec(model.label, single, description=f"learned {model.agent} with the {partner.name} partner")
