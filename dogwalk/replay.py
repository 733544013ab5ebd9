"""Any evaluated episode, again: from its record (``evaluate --json`` or ``study``) or from (family, tank, seed).

Every record carries ``replay``: the family (``--scenario`` value) and what it loads (``source``), the tank
index for random families, the base seed S and the episode's env and policy seed, and the variant (policy,
mechanisms switched off, config and env overrides, the EnvConfig ``preset`` among them; a record written
before records carried it ran in :data:`dogwalk.registry.LEGACY_PRESET`). A random family with currents
(``random:1+current``) redraws the tank's current from its own stream, so it replays too.
:func:`from_record` rebuilds exactly that episode; :func:`run` runs it through the one episode runner, so
its record equals the original bit for bit (tested). ``dogwalk show --from FILE --episode K`` and ``dogwalk show --scenario random:1 --tank K --seed S``
draw it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from dogwalk.errors import EvaluationError
from dogwalk.families import parse_random, resolve_scenario, scenario_for
from dogwalk_env.scenarios import Scenario
from dogwalk_env.scenarios import names as scenario_names
from dogwalk_env.scenarios.fields import describe_value
from dogwalk_policies.runner import EpisodeResult, run_episode
from dogwalk_policies.spec import PolicySpec

if TYPE_CHECKING:
    from dogwalk.study.spec import Variant


#: What :func:`replay_info` writes (``tank`` is informative: the tank is ``source`` at ``base_seed, episode``).
_REPLAY_KEYS: Final[tuple[str, ...]] = ("family", "source", "tank", "episode", "base_seed", "seed", "variant")


@dataclass(kw_only=True)
class Episode:
    """One episode to run again: the policy in both forms, the tank, the seed and the env settings."""

    policy: PolicySpec
    scenario: Scenario
    seed: int
    sensor_noise: bool
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    record: Mapping[str, Any] | None = None

    def run(self, keep_trace: bool = True) -> EpisodeResult:
        return run_episode(self.policy, self.scenario, self.seed, sensor_noise=self.sensor_noise,
                           keep_trace=keep_trace, env_kwargs=self.env_kwargs)


def replay_info(family: str, source: str, episode: int, base_seed: int, variant: Mapping[str, Any]) -> dict[str, Any]:
    """The ``replay`` entry of a record (see the module docstring); a policy given as a path is kept absolute."""
    variant = dict(variant)
    if isinstance(variant.get("policy"), str):
        variant["policy"] = replay_policy(variant["policy"])
    # A random family's source is its family; a file's family is the tank's name, whatever it reads.
    return {"family": family, "source": source, "tank": episode if parse_random(source) is not None else None,
            "episode": episode, "base_seed": base_seed, "seed": base_seed + episode, "variant": variant}


def replay_policy(policy: str) -> str:
    """``policy`` as a replay keeps it: a registered name as it is, a model file or a team run folder
    (``RUN_DIR[:robot[:partner]]``) made absolute, as scenario files are: a relative path replayed from
    another folder names another file, or none."""
    from dogwalk import registry
    from dogwalk_policies.learned_team import TEAM_FILE

    if policy in registry.policy_names():
        return policy
    if Path(policy).is_file() or Path(policy, TEAM_FILE).is_file():
        return str(Path(policy).resolve())
    head, sep, tail = policy.partition(":")
    if sep and Path(head, TEAM_FILE).is_file():
        return f"{Path(head).resolve()}:{tail}"
    return policy


def from_family(policy: str, family: str, tank: int, base_seed: int, noise: bool,
                preset: str | None = None) -> Episode:
    """Episode ``tank`` of ``dogwalk evaluate --scenario family --seed base_seed [--preset preset]``: tank
    (S, K), seed S + K, in :func:`dogwalk.registry.run_preset` ``(policy, preset)``."""
    from dogwalk import registry

    src = resolve_scenario(family)
    return Episode(policy=registry.load_policy(policy), scenario=scenario_for(src.source, base_seed, tank),
                   seed=base_seed + tank, sensor_noise=noise,
                   env_kwargs={"preset": registry.run_preset(policy, preset)[0]}, label=f"{src.label} tank {tank}" if parse_random(family) is not None else src.label)


def from_record(record: Mapping[str, Any], where: str = "the record") -> Episode:
    """The episode a record describes; ``where`` names the record in errors.

    Raises:
        EvaluationError: the record has no ``replay`` entry, or a field of it is malformed (one line naming
            the field, what it holds and what is allowed).
    """
    variant, scenario, seed, label = _read_replay(record, where)
    return Episode(policy=variant.policy_spec(), scenario=scenario, seed=seed, sensor_noise=variant.sensor_noise,
                   env_kwargs=variant.env_kwargs(), label=label, record=record)


def _read_replay(record: Any, where: str) -> tuple[Variant, Scenario, int, str]:
    """The validated ``replay`` entry of ``record``: its variant, tank (current applied), seed and label."""
    from dogwalk.registry import LEGACY_PRESET, policy_names
    from dogwalk.study.spec import variant_from_overrides

    if not isinstance(record, Mapping):
        raise EvaluationError(f"{where}: a record is a mapping with a 'replay' entry (as dogwalk evaluate --json "
                              f"and dogwalk study write it), got {describe_value(record)}")
    info = record.get("replay")
    if info is None:
        raise EvaluationError(f"{where}: the record has no 'replay' entry (records written by dogwalk evaluate "
                              "--json or dogwalk study carry one)")
    if not isinstance(info, Mapping):
        raise EvaluationError(f"{where}: replay must be a mapping with keys {list(_REPLAY_KEYS)}, "
                              f"got {describe_value(info)}")
    family, source = _replay_text(info, "family", where), _replay_text(info, "source", where)
    episode, base_seed, seed = (_replay_count(info, key, where) for key in ("episode", "base_seed", "seed"))
    overrides = _replay_field(info, "variant", where)
    if not isinstance(overrides, Mapping):
        raise EvaluationError(f"{where}: replay.variant must be a mapping with policy, without, config and env, "
                              f"got {describe_value(overrides)}")
    if not isinstance(overrides.get("policy"), str):  # a variant left to default would replay another policy
        found = describe_value(overrides["policy"]) if "policy" in overrides else "nothing"
        raise EvaluationError(f"{where}: replay.variant.policy must be a policy name from {policy_names()}, "
                              f"got {found}")
    label = record.get("variant")
    if label is not None and not isinstance(label, str):
        raise EvaluationError(f"{where}: variant (the variant's name) must be a string, got {describe_value(label)}")
    overrides = dict(overrides)
    env = overrides.get("env")
    if env is not None and not isinstance(env, Mapping):
        raise EvaluationError(f"{where}: replay.variant.env must be a mapping of setting: value, "
                              f"got {describe_value(env)}")
    # A record written before records carried a preset ran in the legacy one.
    overrides["env"] = {"preset": LEGACY_PRESET, **(env or {})}
    variant = variant_from_overrides(overrides, label or overrides["policy"], where=f"{where}: replay.variant")
    try:  # first: a malformed source (random:zz) is then named as the record's field
        scenario = scenario_for(source, base_seed, episode)
    except (ValueError, OSError) as exc:  # ScenarioError is a ValueError; a scenario file may be gone
        raise EvaluationError(f"{where}: replay.source {source!r}: {' '.join(str(exc).split())}") from None
    _check_agrees(record, info, family, source, overrides["policy"], where)
    # The record's own preset and noise are what ran: a replay entry saying otherwise was edited (or lost
    # its env, which then reads as the legacy preset).
    for key, value in (("preset", variant.preset), ("noise", variant.sensor_noise)):
        if key in record and record[key] != value:
            raise EvaluationError(f"{where}: the record's {key} {record[key]!r} is not its replay's {value!r} "
                                  "(replay.variant.env); the record was edited")
    if variant.current is not None:
        scenario = scenario.replace(current=variant.current)
    return variant, scenario, seed, f"{family} tank {episode}" if parse_random(source) is not None else family


def _check_agrees(record: Mapping[str, Any], info: Mapping[str, Any], family: str, source: str, policy: str,
                  where: str) -> None:
    """Refuse a record whose fields contradict each other (an edited file): replayed, it would run and be
    titled as an episode the file never recorded."""
    from dogwalk.registry import policy_names

    seed, episode, base_seed = info["seed"], info["episode"], info["base_seed"]
    if seed != base_seed + episode:
        raise EvaluationError(f"{where}: replay.seed {seed} is not replay.base_seed + replay.episode "
                              f"({base_seed} + {episode}); the record was edited")
    # A built-in or random source is its own family; a file's family is the tank's name, which is not checked.
    if (source in scenario_names() or parse_random(source) is not None) and family != source:
        raise EvaluationError(f"{where}: replay.family {family!r} is not replay.source {source!r}, which it is "
                              "for a built-in or random family; the record was edited")
    top = {"seed": seed, "episode": episode,
           # An evaluate record names its scenario by the family's label; a study's by the family.
           "scenario": family, "family": family}
    if record.get("policy") in policy_names():
        top["policy"] = policy
    for key, value in top.items():
        if key in record and record[key] != value:
            raise EvaluationError(f"{where}: the record's {key} {record[key]!r} is not its replay's {value!r}; "
                                  "the record was edited")


def _replay_field(info: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in info:
        raise EvaluationError(f"{where}: replay.{key} is missing; a replay entry has {list(_REPLAY_KEYS)}")
    return info[key]


def _replay_text(info: Mapping[str, Any], key: str, where: str) -> str:
    value = _replay_field(info, key, where)
    if not isinstance(value, str):
        raise EvaluationError(f"{where}: replay.{key} must be a string (a --scenario value), "
                              f"got {describe_value(value)}")
    return value


def _replay_count(info: Mapping[str, Any], key: str, where: str) -> int:
    # Exactly an integer: 1.5 or true would be replayed as another episode than the one recorded.
    value = _replay_field(info, key, where)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise EvaluationError(f"{where}: replay.{key} must be an integer >= 0, got {describe_value(value)}")
    return value


def load_record(path: str | Path, episode: int) -> Mapping[str, Any]:
    """Record ``episode`` (its position in ``episodes``) of a JSON file written by evaluate or study, its
    ``replay`` entry validated (:func:`load_episode`).

    Raises:
        EvaluationError: the file is missing or unreadable, ``episode`` is out of range, or the record is
            malformed (naming the file, the episode and the field).
    """
    record, where = _record_at(path, episode)
    _read_replay(record, where)  # validated without building the episode's policy
    return record


def load_episode(path: str | Path, episode: int) -> Episode:
    """The episode that record ``episode`` of a JSON file written by evaluate or study describes, the
    record kept in ``Episode.record``; errors as :func:`load_record`'s."""
    return from_record(*_record_at(path, episode))


def _record_at(path: str | Path, episode: int) -> tuple[Any, str]:
    """Record ``episode`` of the JSON file ``path``, not yet validated, and how errors name it."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise EvaluationError(f"--from {str(p)!r}: no such file") from None
    except (OSError, ValueError) as exc:  # ValueError: bad UTF-8 or JSON, a 5000-digit number
        raise EvaluationError(f"--from {str(p)!r}: not a readable JSON file ({' '.join(str(exc).split())})") from None
    except RecursionError:
        raise EvaluationError(f"--from {str(p)!r}: not a readable JSON file (nested too deeply)") from None
    episodes = doc.get("episodes") if isinstance(doc, Mapping) else None
    if not isinstance(episodes, list) or not episodes:
        raise EvaluationError(f"--from {str(p)!r}: no 'episodes' list (a dogwalk evaluate or study JSON)")
    if not 0 <= episode < len(episodes):
        raise EvaluationError(f"--episode must be in 0..{len(episodes) - 1} for {p}, got {episode}")
    # Named here, where the file and the index are known, so that an error names them.
    return episodes[episode], f"--from {str(p)!r}: episodes[{episode}]"


#: The measured keys a replay gives again, bit for bit on one machine and code (README, "Replay any episode").
REPLAYED_KEYS: Final[tuple[str, ...]] = ("outcome", "time_s", "asv_path_m", "auv_path_m", "min_clearance_m",
                                         "reward")


def differences(record: Mapping[str, Any], result: EpisodeResult) -> list[str]:
    """Where the replayed ``result`` differs from the ``record`` it replays: ``key recorded -> replayed``
    for each of :data:`REPLAYED_KEYS` the record holds (empty: the replay is the recorded episode)."""
    now = result.summary()
    return [f"{k} {record[k]!r} -> {now[k]!r}" for k in REPLAYED_KEYS if k in record and record[k] != now[k]]
