"""The one-line value checks shared by the configuration (:mod:`dogwalk_env.config`) and the vehicle
models (:mod:`dogwalk_env.physics.vehicles`), which config itself imports: a leaf module, so both can."""

from __future__ import annotations

import numpy as np

__all__ = ["check_choice", "check_flag"]


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    """ValueError naming ``name`` and the allowed ``choices`` unless ``value`` is one of them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")


def check_flag(name: str, value: object) -> None:
    """ValueError naming ``name`` unless ``value`` is a bool (``bool("no")`` is True: refuse, not guess)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
