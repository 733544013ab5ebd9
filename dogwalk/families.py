"""Scenario values as the command line takes them: built-in names, YAML files and random families.

A random family is ``random`` (1-3 obstacles), ``random:K`` or ``random:MIN-MAX``, optionally followed by
``+current`` (a random horizontal current of at most :data:`DEFAULT_MAX_CURRENT` m/s in every tank) or
``+current=MAX`` (at most MAX m/s): ``random:1+current``, ``random+current=0.05``. Tank ``i`` of a run
with seed ``S`` is ``random_scenario(default_rng(SeedSequence([S, i])))``: the same tank for every policy,
so policies are compared on one set of tanks. Its current is ``random_current(default_rng(SeedSequence([S,
i, CURRENT_STREAM])), MAX)``, a stream of its own, so a family with currents has the same obstacles,
starts and paths as the one without.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from dogwalk.errors import EvaluationError
from dogwalk_env.config import MAX_RANDOM_OBSTACLES  # noqa: F401 -- re-exported: the families' bound
from dogwalk_env.scenarios import Scenario, ScenarioError, load, names, random_current, random_scenario
from dogwalk_env.scenarios.files import YAML_SUFFIXES
from dogwalk_env.scenarios.limits import MAX_CURRENT
from dogwalk_env.scenarios.random_tanks import DEFAULT_MAX_CURRENT

RANDOM: Final[str] = "random"
#: The suffix of a random family with currents (``random:1+current``, ``random:1+current=0.05``).
CURRENT_SUFFIX: Final[str] = "+current"
#: Third entropy word of a tank's current stream (ASCII "curr"): SeedSequence([S, i, CURRENT_STREAM]).
CURRENT_STREAM: Final[int] = 0x63757272
_FORMS: Final[str] = (f"random, random:K or random:MIN-MAX with 0 <= MIN <= MAX <= {MAX_RANDOM_OBSTACLES}, "
                      f"optionally followed by +current or +current=SPEED (m/s, 0 < SPEED <= {MAX_CURRENT})")


@dataclass(frozen=True)
class RandomFamily:
    """A parsed random-family value: obstacle counts and the top current speed (None: still water)."""

    counts: tuple[int, int]
    current_max: float | None = None


@dataclass(frozen=True, kw_only=True)
class ScenarioSource:
    """A ``--scenario`` value: ``label`` names it in tables, ``source`` is what episodes load."""

    label: str
    source: str  # a built-in name, a random family, or an absolute path to a YAML file


def parse_family(value: str) -> RandomFamily | None:
    """A random-family value (see the module docstring) parsed; None for any other value.

    Raises:
        EvaluationError: a malformed count or current (the message lists the allowed forms).
    """
    if value != RANDOM and not value.startswith((RANDOM + ":", RANDOM + "+")):
        return None
    bad = EvaluationError(f"bad random scenario {value!r}: use {_FORMS}")
    head, plus, tail = value.partition("+")
    current: float | None = None
    if plus:
        name, eq, speed = tail.partition("=")
        if "+" + name != CURRENT_SUFFIX:
            raise bad
        if eq and speed != speed.strip():
            raise bad
        try:
            current = float(speed) if eq else DEFAULT_MAX_CURRENT
        except ValueError:
            raise bad from None
        if not 0.0 < current <= MAX_CURRENT:  # also refuses nan
            raise bad
    if head == RANDOM:
        return RandomFamily((1, 3), current)
    if not head.startswith(RANDOM + ":"):
        raise bad
    lo, dash, hi = head[len(RANDOM) + 1 :].partition("-")
    if not lo.isdigit() or not lo.isascii() or (dash and not (hi.isdigit() and hi.isascii())):
        raise bad  # int() would take " 1" and "random:1-" would read as random:1
    counts = (int(lo), int(hi) if dash else int(lo))
    if not 0 <= counts[0] <= counts[1] <= MAX_RANDOM_OBSTACLES:
        raise bad
    return RandomFamily(counts, current)


def parse_random(value: str) -> tuple[int, int] | None:
    """Obstacle counts of a random-family value (``random`` is 1-3); None for any other value. Raises
    EvaluationError for a malformed family."""
    family = parse_family(value)
    return None if family is None else family.counts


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
    if Path(value).suffix.lower() not in YAML_SUFFIXES:  # neither a name nor a file: say every form
        raise ScenarioError("scenario", f"unknown scenario {value!r}: give a built-in name ({', '.join(names())}), "
                                        f"a .yaml/.yml file, or a random family: {_FORMS}")
    scenario = load(value)
    # A file is labelled by its tank's name, unless that reads as a built-in or a random family (an
    # exported random tank is named "random"): then by the path given, so no row passes for another tank.
    label = value if _names_another(scenario.name) else scenario.name
    return ScenarioSource(label=label, source=str(Path(value).resolve()))


def _names_another(label: str) -> bool:
    if label in names():
        return True
    try:
        return parse_random(label) is not None
    except Exception:  # noqa: BLE001 -- a malformed family ("random+x") still reads as one
        return label.startswith((f"{RANDOM}:", f"{RANDOM}+"))


def resolve_scenarios(values: Iterable[str]) -> list[ScenarioSource]:
    """Resolve each value, dropping repeats; labels are made unique (a file's path when names clash)."""
    out: list[ScenarioSource] = []
    for value in values:
        src = resolve_scenario(value)
        if any(s.source == src.source for s in out):
            continue
        if any(s.label == src.label for s in out):
            src = ScenarioSource(label=value, source=src.source)
        if any(s.label == src.label for s in out):  # the same path given twice in two spellings
            src = ScenarioSource(label=src.source, source=src.source)
        out.append(src)
    return out


def random_tank(seed: int, episode: int, n_obstacles: tuple[int, int] = (1, 3),
                current_max: float | None = None) -> Scenario:
    """Tank ``episode`` of a random-family run with seed ``seed`` (the same for every policy), with a random
    current of at most ``current_max`` m/s drawn from the tank's own current stream (None: still water)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(episode)]))
    tank = random_scenario(rng, n_obstacles=n_obstacles, name=RANDOM)
    if current_max is None:
        return tank
    stream = np.random.default_rng(np.random.SeedSequence([int(seed), int(episode), CURRENT_STREAM]))
    return tank.replace(current=random_current(stream, current_max))


def scenario_for(source: str, seed: int, episode: int) -> Scenario:
    """The scenario episode ``episode`` of a run with seed ``seed`` runs on."""
    family = parse_family(source)
    if family is None:
        return load(source)
    return random_tank(seed, episode, family.counts, family.current_max)
