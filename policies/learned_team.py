"""Learned teams: both robots acting with the RLlib modules of a ``dogwalk train --algo ippo|mappo`` run.

A run directory holds ``team.json`` (the algorithm, the checkpoint to act with and each robot's
observation bounds and field names from training; a run without the names was trained on the fields
before ``tag_age``) and RLlib checkpoints under ``checkpoints/``. :func:`load_team`
rebuilds each robot's RLModule from the checkpoint (``RLModule.from_checkpoint``, RLlib's documented
way) and :func:`team_spec` makes a :class:`~dogwalk_policies.spec.PolicySpec` of it: both robots
learned, or one learned beside a scripted partner's controller for the other (the mixed pairs).

Each robot acts on its own observation only, normalised with its training bounds
(:func:`dogwalk_policies.learned.normalize_observation`), deterministically: the mean of the module's
inference distribution (``forward_inference`` and ``to_deterministic``), clipped to the action Box. A
MAPPO module gets ``{"obs": own}``: its critic and the global state play no part in acting. The batched
form runs each module once per step on all N tanks. Loading needs torch and ``ray[rllib]``.

``--policy`` spells these ``RUN_DIR`` (both learned), ``RUN_DIR:auv`` (learned AUV, scripted ASV),
``RUN_DIR:asv`` (learned ASV, scripted AUV), optionally ``RUN_DIR:auv:PARTNER`` to name the scripted
policy (default dog_walking) (:func:`parse_team`); the shipped team ``learned_team`` (:data:`SHIPPED`)
stands for its folder.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from dogwalk_policies.base import Controller, ControllerRecord, MultiAgentPolicy
from dogwalk_policies.learned import normalize_observation, trained_columns
from dogwalk_policies.spec import PolicySpec

#: The run's description, written by training beside its checkpoints.
TEAM_FILE = "team.json"
#: The robots.
AGENTS = ("asv", "auv")
#: Install hint for loading a team.
RLLIB_HINT = "pip install torch==2.13.0 && pip install \"ray[rllib]==2.60.0\""
#: Teams shipped with the package, by name (docs/learned_team.md): a run folder with its chosen checkpoint.
SHIPPED: dict[str, Path] = {"learned_team": Path(__file__).parent / "learned_team_mappo"}


def _folder(name: str) -> str:
    return str(SHIPPED[name]) if name in SHIPPED else name


def is_team_run(value: str) -> bool:
    """Whether ``value`` names a team run (``RUN_DIR`` or ``RUN_DIR:agent[:partner]``, or a shipped name)."""
    return Path(_folder(value), TEAM_FILE).is_file() or Path(parse_team(value)[0], TEAM_FILE).is_file()


def parse_team(value: str) -> tuple[str, tuple[str, ...], str]:
    """``RUN_DIR[:asv|:auv[:PARTNER]]`` -> (run dir, the learned robots, the scripted partner's name); a
    shipped name (``learned_team``) stands for its folder."""
    if Path(_folder(value), TEAM_FILE).is_file():
        return _folder(value), AGENTS, "dog_walking"
    head, _, tail = value.partition(":")
    parts = tail.split(":") if tail else []
    if not parts or parts[0] not in AGENTS or len(parts) > 2:
        return value, AGENTS, "dog_walking"
    return _folder(head), (parts[0],), parts[1] if len(parts) == 2 else "dog_walking"


@dataclass(frozen=True)
class LearnedTeam:
    """Each robot's RLlib module and training-time observation bounds."""

    label: str
    algo: str
    modules: Mapping[str, Any]
    bounds: Mapping[str, tuple[np.ndarray, np.ndarray]]
    #: Each robot's observation fields in training (team.json ``observation_fields``; None: a run saved
    #: before it named them, trained on the fields before ``tag_age``).
    fields: Mapping[str, Sequence[str] | None] | None = None

    def columns(self, agent: str, env_fields: Mapping[str, slice]) -> np.ndarray:
        """The entries of the env's observation that ``agent``'s module reads (learned.trained_columns)."""
        cols = trained_columns(env_fields, (self.fields or {}).get(agent))
        if len(cols) != len(self.bounds[agent][0]):
            raise ValueError(f"the {agent} module was trained on {len(self.bounds[agent][0])} observation entries, "
                             f"its fields have {len(cols)} in this env")
        return cols


def require_rllib() -> None:
    """A one-line ImportError naming the install command when RLlib or torch is missing."""
    import importlib.util

    missing = [m for m in ("torch", "ray", "tree") if importlib.util.find_spec(m) is None]
    if missing:
        raise ImportError(f"{' and '.join(missing)} not installed: learned teams need RLlib: {RLLIB_HINT}")


#: The entries of ``team.json`` that loading a team reads.
_META_KEYS: tuple[str, ...] = ("algo", "checkpoint", "observation_bounds")


def read_meta(run_dir: str | Path) -> dict[str, Any]:
    """The run's ``team.json`` (ValueError naming the file and what is wrong when it cannot be used)."""
    path = Path(run_dir) / TEAM_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: not a team run of 'dogwalk train --algo ippo|mappo'")
    written = "written by dogwalk train --algo ippo|mappo"
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid JSON ({exc}); a team.json is {written}") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: must hold a JSON object ({written}), got {type(meta).__name__}")
    missing = [k for k in _META_KEYS if k not in meta]
    if missing:
        raise ValueError(f"{path}: missing {', '.join(map(repr, missing))} ({written})")
    bounds = meta["observation_bounds"]
    if not isinstance(bounds, dict) or set(bounds) != set(AGENTS):
        raise ValueError(f"{path}: observation_bounds must map each of {list(AGENTS)} to [low, high]")
    return meta


def module_dir(checkpoint: str | Path, agent: str) -> Path:
    """Where an Algorithm checkpoint keeps the learner's module of ``agent``."""
    return Path(checkpoint) / "learner_group" / "learner" / "rl_module" / agent


#: RLlib's notice that ``RLModule(config=...)`` is deprecated (logger, words of the message): RLModule's
#: own constructor builds that config (ray 2.60), so every load printed it although nothing here uses it.
RLMODULE_CONFIG_NOTICE: Final[tuple[str, str]] = ("ray._common.deprecation", "RLModule(config=[RLModuleConfig object])")


def _not_rlmodule_config_notice(record: logging.LogRecord) -> bool:
    return RLMODULE_CONFIG_NOTICE[1] not in record.getMessage()


@contextlib.contextmanager
def _quiet_rlmodule_config() -> Iterator[None]:
    log = logging.getLogger(RLMODULE_CONFIG_NOTICE[0])
    log.addFilter(_not_rlmodule_config_notice)
    try:
        yield
    finally:
        log.removeFilter(_not_rlmodule_config_notice)


@functools.lru_cache(maxsize=8)
def load_team(run_dir: str, checkpoint: str | None = None) -> LearnedTeam:
    """The modules of ``run_dir``'s chosen checkpoint (``team.json``'s, or ``checkpoint``), loaded once."""
    meta = read_meta(run_dir)
    require_rllib()
    from ray.rllib.core.rl_module.rl_module import RLModule

    ckpt = Path(checkpoint) if checkpoint is not None else Path(run_dir) / meta["checkpoint"]
    modules = {}
    for a in AGENTS:
        path = module_dir(ckpt, a)
        if not path.is_dir():
            raise FileNotFoundError(f"no module of {a} in checkpoint {ckpt} (looked for {path})")
        with _quiet_rlmodule_config():
            module = RLModule.from_checkpoint(str(path.resolve()))  # RLlib takes absolute paths (or URIs)
        module.eval()
        modules[a] = module
    bounds = {a: (np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64))
              for a, (lo, hi) in meta["observation_bounds"].items()}
    shipped = [name for name, folder in SHIPPED.items() if Path(run_dir) == folder]
    label = shipped[0] if shipped else f"{meta['algo']}:{run_dir}"
    fields = meta.get("observation_fields")
    return LearnedTeam(label=label, algo=meta["algo"], modules=modules, bounds=bounds,
                       fields=None if fields is None else {a: tuple(fields[a]) for a in AGENTS})


def deterministic_actions(module: Any, obs: np.ndarray) -> np.ndarray:
    """The module's deterministic actions ``[B, act_dim]`` for normalised own observations ``[B, obs_dim]``."""
    import gymnasium as gym
    import torch
    from ray.rllib.core.columns import Columns

    x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
    batch = {Columns.OBS: {"obs": x} if isinstance(module.observation_space, gym.spaces.Dict) else x}
    with torch.no_grad():
        inputs = module.forward_inference(batch)[Columns.ACTION_DIST_INPUTS]
        actions = module.get_inference_action_dist_cls().from_logits(inputs).to_deterministic().sample()
    return np.clip(actions.numpy(), -1.0, 1.0).astype(np.float32)


def _record(observation: np.ndarray, fields: Mapping[str, slice]) -> ControllerRecord:
    return ControllerRecord(zone="safe" if observation[fields["tag_detected"]][0] > 0.5 else "lost")


class TeamController(Controller):
    """One robot of a learned team (the single-episode form)."""

    def __init__(self, agent: str, fields: Mapping[str, slice], dt: float, module: Any,
                 bounds: tuple[np.ndarray, np.ndarray], columns: np.ndarray | None = None) -> None:
        super().__init__(agent, fields, dt)
        self.module = module
        self._lo = np.asarray(bounds[0], dtype=np.float64)
        self._span = np.asarray(bounds[1], dtype=np.float64) - self._lo
        self._columns = np.arange(len(self._lo)) if columns is None else np.asarray(columns, dtype=np.intp)

    def __deepcopy__(self, memo: dict) -> TeamController:
        # Read-only at inference: share the module instead of copying it.
        return TeamController(self.agent, self.fields, self.dt, self.module, (self._lo, self._lo + self._span),
                              self._columns)

    def reset(self, seed: int | None = None) -> None:
        self.record = ControllerRecord()

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = normalize_observation(np.asarray(observation)[self._columns], self._lo, self._span)
        self.record = _record(observation, self.fields)
        return deterministic_actions(self.module, obs[None])[0]


class TeamBatchedPolicy:
    """The learned robots over N tanks (one forward pass per robot and step); the partner's batched form
    for a scripted robot."""

    def __init__(self, team: LearnedTeam, env: Any, n_envs: int, learned: Sequence[str],
                 partner: PolicySpec | None, name: str) -> None:
        self.name = name
        self.n_envs = int(n_envs)
        self.team = team
        self.learned = tuple(learned)
        self.partner = partner.make_batched(env, n_envs) if partner is not None and len(self.learned) < 2 else None
        self.fields = {a: dict(env.observation_fields(a)) for a in AGENTS}
        self._columns = {a: team.columns(a, self.fields[a]) for a in self.learned}
        self._last: dict[str, np.ndarray] = {}

    def reset(self, mask: np.ndarray | None = None, seeds: Sequence[int] | None = None) -> None:
        if self.partner is not None:
            self.partner.reset(mask, seeds)

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = dict(self.partner.act(observations)) if self.partner is not None else {}
        for a in self.learned:
            lo, hi = self.team.bounds[a]
            own = np.asarray(observations[a])[:, self._columns[a]]
            out[a] = deterministic_actions(self.team.modules[a], normalize_observation(own, lo, hi - lo))
            self._last[a] = np.asarray(observations[a])
        return {a: out[a] for a in observations}

    def levels(self) -> dict[str, np.ndarray]:
        levels = dict(self.partner.levels()) if self.partner is not None else {}
        return {a: levels[a] if a not in self.learned else np.zeros(self.n_envs, dtype=np.int64) for a in AGENTS}

    def records(self, i: int) -> dict[str, ControllerRecord]:
        recs = dict(self.partner.records(i)) if self.partner is not None else {}
        for a in self.learned:
            recs[a] = _record(self._last[a][i], self.fields[a]) if a in self._last else ControllerRecord()
        return recs


def team_spec(team: LearnedTeam, learned: Sequence[str] = AGENTS, partner: PolicySpec | None = None) -> PolicySpec:
    """The team as a policy: the ``learned`` robots act with their modules, the others with ``partner``'s
    controllers (required when one robot is scripted)."""
    learned = tuple(a for a in AGENTS if a in learned)
    if not learned or set(learned) - set(AGENTS):
        raise ValueError(f"learned must name robots among {AGENTS}, got {learned!r}")
    if len(learned) < 2 and partner is None:
        raise ValueError("a mixed pair needs the scripted partner's spec")
    name = team.label if len(learned) == 2 else f"{team.label}:{learned[0]}+{partner.name}"  # type: ignore[union-attr]

    def single(env: Any) -> MultiAgentPolicy:
        controllers: dict[str, Controller] = {}
        scripted = partner.make(env).controllers if len(learned) < 2 else {}  # type: ignore[union-attr]
        for a in AGENTS:
            if a in learned:
                fields = env.observation_fields(a)
                controllers[a] = TeamController(a, fields, env.config.dt, team.modules[a], team.bounds[a],
                                                team.columns(a, fields))
            else:
                controllers[a] = scripted[a]
        return MultiAgentPolicy(controllers, name=name)

    def batched(env: Any, n_envs: int) -> TeamBatchedPolicy:
        return TeamBatchedPolicy(team, env, n_envs, learned, partner, name)

    what = "both robots learned" if len(learned) == 2 else f"learned {learned[0]} with the {partner.name} partner"  # type: ignore[union-attr]
    return PolicySpec(name, single, batched=batched, description=f"{team.algo} team ({what})")
