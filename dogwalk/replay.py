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
from typing import Any

from dogwalk.errors import EvaluationError
from dogwalk.families import parse_random, resolve_scenario, scenario_for
from dogwalk_env.scenarios import Scenario
from dogwalk_policies.runner import EpisodeResult, run_episode
from dogwalk_policies.spec import PolicySpec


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
    """The ``replay`` entry of a record (see the module docstring)."""
    return {"family": family, "source": source, "tank": episode if parse_random(family) is not None else None,
            "episode": episode, "base_seed": base_seed, "seed": base_seed + episode, "variant": dict(variant)}


def from_family(policy: str, family: str, tank: int, base_seed: int, noise: bool,
                preset: str | None = None) -> Episode:
    """Episode ``tank`` of ``dogwalk evaluate --scenario family --seed base_seed [--preset preset]``: tank
    (S, K), seed S + K, in :func:`dogwalk.registry.run_preset` ``(policy, preset)``."""
    from dogwalk import registry

    src = resolve_scenario(family)
    return Episode(policy=registry.get(policy), scenario=scenario_for(src.source, base_seed, tank),
                   seed=base_seed + tank, sensor_noise=noise,
                   env_kwargs={"preset": registry.run_preset(policy, preset)[0]}, label=f"{src.label} tank {tank}" if parse_random(family) is not None else src.label)


def from_record(record: Mapping[str, Any]) -> Episode:
    """The episode a record describes.

    Raises:
        EvaluationError: the record has no ``replay`` entry, or it is malformed.
    """
    from dogwalk.study.spec import StudyError, variant_from_overrides

    info = record.get("replay")
    if not isinstance(info, Mapping):
        raise EvaluationError("the record has no 'replay' entry (records written by dogwalk evaluate --json or "
                              "dogwalk study carry one)")
    from dogwalk.registry import LEGACY_PRESET

    try:
        overrides = dict(info["variant"])
        overrides["env"] = {"preset": LEGACY_PRESET, **dict(overrides.get("env") or {})}
        variant = variant_from_overrides(overrides, str(record.get("variant") or info["variant"]["policy"]))
        scenario = scenario_for(str(info["source"]), int(info["base_seed"]), int(info["episode"]))
        seed = int(info["seed"])
    except (KeyError, TypeError, ValueError, StudyError) as exc:
        raise EvaluationError(f"the record's replay entry is malformed: {exc}") from None
    if variant.current is not None:
        scenario = scenario.replace(current=variant.current)
    return Episode(policy=variant.policy_spec(), scenario=scenario, seed=seed, sensor_noise=variant.sensor_noise,
                   env_kwargs=variant.env_kwargs(), label=str(info["family"]), record=record)


def load_record(path: str | Path, episode: int) -> Mapping[str, Any]:
    """Record ``episode`` (its position in ``episodes``) of a JSON file written by evaluate or study."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise EvaluationError(f"--from {str(p)!r}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise EvaluationError(f"--from {str(p)!r}: not a readable JSON file ({exc})") from None
    episodes = doc.get("episodes") if isinstance(doc, Mapping) else None
    if not isinstance(episodes, list) or not episodes:
        raise EvaluationError(f"--from {str(p)!r}: no 'episodes' list (a dogwalk evaluate or study JSON)")
    if not 0 <= episode < len(episodes):
        raise EvaluationError(f"--episode must be in 0..{len(episodes) - 1} for {p}, got {episode}")
    return episodes[episode]
