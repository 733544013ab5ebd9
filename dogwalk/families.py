"""Scenario values as the command line takes them: built-in names, YAML files and random families.

A random family is ``random`` (1-3 obstacles), ``random:K`` or ``random:MIN-MAX``. Tank ``i`` of a run
with seed ``S`` is ``random_scenario(default_rng(SeedSequence([S, i])))``: the same tank for every policy,
so policies are compared on one set of tanks.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from dogwalk.errors import EvaluationError
from dogwalk_env.scenarios import Scenario, load, names, random_scenario

RANDOM: Final[str] = "random"
#: Most obstacles a random family may ask for.
MAX_RANDOM_OBSTACLES: Final[int] = 10


@dataclass(frozen=True, kw_only=True)
class ScenarioSource:
    """A ``--scenario`` value: ``label`` names it in tables, ``source`` is what episodes load."""

    label: str
    source: str  # a built-in name, a random family, or an absolute path to a YAML file


def parse_random(value: str) -> tuple[int, int] | None:
    """Obstacle counts of a random-family value: ``random`` (1-3), ``random:K`` or ``random:MIN-MAX``;
    None for any other value. Raises EvaluationError for a malformed count."""
    if value == RANDOM:
        return (1, 3)
    if not value.startswith(RANDOM + ":"):
        return None
    spec = value[len(RANDOM) + 1 :]
    try:
        lo, _, hi = spec.partition("-")
        counts = (int(lo), int(hi) if hi else int(lo))
    except ValueError:
        counts = (-1, -1)
    if not 0 <= counts[0] <= counts[1] <= MAX_RANDOM_OBSTACLES:
        raise EvaluationError(f"bad random scenario {value!r}: use random, random:K or random:MIN-MAX with "
                              f"0 <= MIN <= MAX <= {MAX_RANDOM_OBSTACLES}")
    return counts


def resolve_scenario(value: str) -> ScenarioSource:
    """Check a ``--scenario`` value (built-in name, random family or a YAML path) and load it once.

    Raises:
        ScenarioError: unknown name or invalid file (naming the file and the field).
        FileNotFoundError: the YAML file does not exist.
    """
    if parse_random(value) is not None:
        return ScenarioSource(label=value, source=value)
    if value in names():
        return ScenarioSource(label=value, source=value)
    scenario = load(value)
    return ScenarioSource(label=scenario.name, source=str(Path(value).resolve()))


def resolve_scenarios(values: Iterable[str]) -> list[ScenarioSource]:
    """Resolve each value, dropping repeats; labels are made unique (a file's path when names clash)."""
    out: list[ScenarioSource] = []
    for value in values:
        src = resolve_scenario(value)
        if any(s.source == src.source for s in out):
            continue
        if any(s.label == src.label for s in out):
            src = ScenarioSource(label=value, source=src.source)
        out.append(src)
    return out


def random_tank(seed: int, episode: int, n_obstacles: tuple[int, int] = (1, 3)) -> Scenario:
    """Tank ``episode`` of a random-family run with seed ``seed`` (the same for every policy)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(episode)]))
    return random_scenario(rng, n_obstacles=n_obstacles, name=RANDOM)


def scenario_for(source: str, seed: int, episode: int) -> Scenario:
    """The scenario episode ``episode`` of a run with seed ``seed`` runs on."""
    counts = parse_random(source)
    return random_tank(seed, episode, counts) if counts is not None else load(source)
