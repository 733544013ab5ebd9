"""The one registry of named policies: a name -> its :class:`~dogwalk_policies.spec.PolicySpec`.

The registry lives on the application floor because it is the only floor that sees every policy: the
scripted ones (:mod:`dogwalk_policies`), the baseline (:mod:`dogwalk_baselines`) and the learned ones. Each
spec carries both forms of its policy (one episode, N tanks). Beside the names, ``--policy`` takes the
path of a trained ``model.zip`` (paired with the scripted partner its ``config.json`` names).

A learned policy runs in the :class:`~dogwalk_env.EnvConfig` preset it was trained in (its
``config.json``'s ``preset``; :data:`LEGACY_PRESET` for models saved before the field existed), unless the
user asks for another one (:func:`run_preset`); scripted policies run in the requested preset.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Final

from dogwalk.errors import EvaluationError
from dogwalk_baselines.ibvs import IBVS
from dogwalk_env.config import PRESETS, EnvConfig
from dogwalk_policies.dog_walking import DOG_WALKING, DOG_WALKING_PAPER
from dogwalk_policies.spec import RANDOM, PolicySpec

#: Suffixes taken as learned-model files when given to ``--policy``.
MODEL_SUFFIXES: Final[tuple[str, ...]] = (".zip",)
#: Shipped trained models, by name (dogwalk_policies/learned_auv, docs/learned_auv.md; learned_team:
#: dogwalk_policies/learned_team_mappo, docs/learned_team.md).
LEARNED: Final[tuple[str, ...]] = ("learned_auv", "learned_team")

#: The preset of every model (and record) saved before presets were recorded: the only one there was.
LEGACY_PRESET: Final[str] = "ideal"

_SCRIPTED: dict[str, PolicySpec] = {spec.name: spec for spec in (DOG_WALKING, DOG_WALKING_PAPER, IBVS, RANDOM)}


class UnknownPolicyError(KeyError):
    """A name that is neither registered nor a model file (the message lists the known names)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


def register(spec: PolicySpec) -> None:
    """Add (or replace) a policy under ``spec.name``."""
    _SCRIPTED[spec.name] = spec


def scripted_names() -> list[str]:
    """The registered scripted policies (the ones that can partner a learned robot), sorted."""
    return sorted(_SCRIPTED)


def policy_names() -> list[str]:
    """The registered policy names (scripted, baseline and shipped learned)."""
    return sorted([*_SCRIPTED, *LEARNED])


def is_model_path(value: str) -> bool:
    """Whether ``value`` names a learned-model file rather than a registered policy."""
    return value not in _SCRIPTED and value not in LEARNED and (
        os.path.isfile(value) or Path(value).suffix.lower() in MODEL_SUFFIXES)


def get(name: str) -> PolicySpec:
    """The spec of a registered name, a shipped learned model, a ``model.zip`` path, or a team run directory
    (``RUN_DIR`` both robots learned; ``RUN_DIR:auv`` / ``RUN_DIR:asv`` that robot learned beside
    dog_walking's other one, ``RUN_DIR:auv:PARTNER`` beside PARTNER's).

    Raises:
        UnknownPolicyError: anything else.
        ImportError: a learned model without the ``rl`` extra (the message says what to install).
        FileNotFoundError: a model path that does not exist, or has no ``config.json`` beside it.
    """
    if name in _SCRIPTED:
        return _SCRIPTED[name]
    from dogwalk_policies.learned_team import is_team_run

    if is_team_run(name):  # a `dogwalk train --algo ippo|mappo` run: RUN_DIR, RUN_DIR:auv, RUN_DIR:asv[:PARTNER]
        from dogwalk_policies.learned_team import load_team, parse_team, team_spec

        run, learned, partner = parse_team(name)
        if len(learned) < 2 and partner not in _SCRIPTED:  # a learned partner would bring its own partner along
            raise UnknownPolicyError(f"the partner in {name!r} must be a scripted policy "
                                     f"({', '.join(scripted_names())}), got {partner!r}")
        return team_spec(load_team(run), learned, get(partner) if len(learned) < 2 else None)
    if name in LEARNED or is_model_path(name):
        from dogwalk_policies.learned import learned_spec, load_model

        if name not in LEARNED and not os.path.isfile(name):
            raise FileNotFoundError(f"model file {name} does not exist" + (" (it is a folder)" if os.path.isdir(name)
                                                                           else ""))
        model = load_model(name)
        return learned_spec(model, get(model.partner))
    raise UnknownPolicyError(f"unknown policy {name!r}; known policies: {', '.join(policy_names())} "
                             "(or the path of a trained model.zip)")


def trained_preset(name: str) -> str | None:
    """The preset a learned policy (shipped name, ``model.zip`` path or team run) was trained in, read from
    its ``config.json`` (:data:`LEGACY_PRESET` where it records none); None for any other policy.

    Raises:
        FileNotFoundError: a team run without its ``config.json``.
        ValueError: a ``config.json`` that is not a JSON object, or names no known preset (each naming the file).
    """
    if name in _SCRIPTED:
        return None
    from dogwalk_policies.learned import read_config
    from dogwalk_policies.learned_team import is_team_run, parse_team

    team = is_team_run(name)
    if team:
        path = Path(parse_team(name)[0]) / "config.json"
    elif name in LEARNED or is_model_path(name):
        from dogwalk_policies.learned import resolve

        model = resolve(name)
        path = next((p for p in (model.parent / "config.json", model.parent.parent / "config.json") if p.is_file()),
                    model.parent / "config.json")
    else:
        return None
    if not path.is_file():
        if team:  # every team run writes one: without it the preset would be a guess
            raise FileNotFoundError(f"no config.json in the team run {path.parent}: it records the preset the "
                                    "team was trained in")
        return LEGACY_PRESET  # get() names a model's missing config when the policy is built
    config = read_config(path)
    if not isinstance(config, dict):
        raise ValueError(f"{path} is not a training config: a JSON object of the run's settings, got "
                         f"{type(config).__name__}")
    preset = config.get("preset", LEGACY_PRESET)
    if preset not in PRESETS:
        raise ValueError(f"{path}: preset must be one of {', '.join(map(repr, PRESETS))}, got {preset!r}")
    return str(preset)


def run_preset(name: str, requested: str | None = None) -> tuple[str, str | None]:
    """The preset policy ``name`` runs in, and a one-line warning or None.

    ``requested`` None: a learned policy's training preset, otherwise ``EnvConfig().preset``. An explicit
    ``requested`` always wins; the warning says so when it differs from a learned policy's training preset.
    """
    trained = trained_preset(name)
    if requested is None:
        return (trained or EnvConfig().preset), None
    if trained is not None and trained != requested:
        return requested, (f"{name} was trained in preset {trained!r} and runs in {requested!r} as asked; "
                           f"its results there measure a policy outside its training conditions")
    return requested, None


def load_policy(value: str) -> PolicySpec:
    """``get(value)``, a learned model that fails to load named in one line (:func:`load_errors`)."""
    with load_errors(value):
        return get(value)


@contextlib.contextmanager
def load_errors(value: str) -> Iterator[None]:
    """A learned policy's failure to load (or to build), as one EvaluationError line naming it."""
    try:
        yield
    except ImportError as exc:
        raise EvaluationError(f"cannot load the learned policy {value!r}: {exc}") from None
    except Exception as exc:  # a user's model file can fail in many ways (zip, torch, config): name it
        if value in policy_names() and value not in LEARNED:
            raise
        raise EvaluationError(f"cannot load the learned policy {value!r}: {_reason(exc)}") from None


def _reason(exc: BaseException) -> str:
    """An exception's message inside ours: a KeyError's without its quotes, SB3's without its own "Error: ",
    and a message-less one's type (io.UnsupportedOperation on a damaged checkpoint)."""
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    return text.removeprefix("Error: ") or type(exc).__name__
