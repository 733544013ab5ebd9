"""A training run's ``config.json``: a frozen dataclass written as JSON and read back with every field checked,
so that a damaged or hand-edited file is refused in one line naming the file and the field (shared by the SB3
runs, :class:`dogwalk_baselines.rl.sb3.TrainConfig`, and the team runs,
:class:`dogwalk_baselines.rllib.train.TeamTrainConfig`).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

__all__ = ["SEED_MAX", "JsonConfig", "check_train_seed"]

#: The largest seed ``dogwalk train --seed`` takes: numpy takes seeds below 2**32, and env i (SB3) or runner k
#: (RLlib) gets seed + i, so a new run keeps half the range free for them.
SEED_MAX = 2**31 - 1
#: What a config's seed may be (numpy's seeds): a run saved with a seed past SEED_MAX trained, and resumes.
SEED_LIMIT = 2**32 - 1


class JsonConfig:
    """``config.json`` for a frozen dataclass of a training run: tuples as lists, unknown fields refused."""

    def to_json(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}  # type: ignore[call-overload]

    @classmethod
    def from_json(cls, data: Any) -> Any:
        """The config of a JSON object; ValueError naming the first field that is unknown or of the wrong
        JSON type (the type of the field's default: a list for a tuple, a number for a float)."""
        if not isinstance(data, dict):
            raise ValueError(f"a {cls.__name__} is a JSON object of its fields, got {type(data).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - set(fields))
        if unknown:
            raise ValueError(f"unknown {cls.__name__} field(s) {unknown}; known: {sorted(fields)}")
        for name, value in data.items():
            f = fields[name]
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
            if not _json_fits(value, default):
                raise ValueError(f"field {name!r} must be {_json_kind(default)}, got {json.dumps(value)}")
            if isinstance(default, tuple) and default and not all(_json_fits(v, default[0]) for v in value):
                raise ValueError(f"field {name!r} must be a list like {json.dumps(list(default))}, "
                                 f"got {json.dumps(value)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})

    @classmethod
    def load(cls, path: Path, defaults: dict[str, Any]) -> Any:
        """The config saved at ``path`` (``defaults`` for fields it predates); ValueError naming the file
        and what is wrong when it cannot be read or is not a valid config."""
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise ValueError(f"{path} is not a readable JSON file ({exc})") from None
        try:
            return cls.from_json({**defaults, **data} if isinstance(data, dict) else data)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path} is not a valid run config: {exc}") from None


def check_train_seed(seed: Any) -> None:
    """ValueError unless ``seed`` is an integer from 0 to :data:`SEED_LIMIT`."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_LIMIT:
        raise ValueError(f"seed must be an integer from 0 to {SEED_LIMIT}, got {seed!r}")


def _json_kind(value: Any) -> str:
    """The JSON type of a Python value, as a message names it."""
    if value is None or isinstance(value, bool):
        return "null" if value is None else "a boolean"
    kinds = {int: "an integer", float: "a number", str: "a string", tuple: "a list", list: "a list", dict: "an object"}
    return next((k for t, k in kinds.items() if isinstance(value, t)), type(value).__name__)


def _json_fits(value: Any, default: Any) -> bool:
    """Whether a JSON value has the type of a field's default (any, for a default of None; an integer where
    a number is wanted)."""
    kind, wanted = _json_kind(value), _json_kind(default)
    return default is None or kind == wanted or (wanted == "a number" and kind == "an integer")
