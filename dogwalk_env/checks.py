"""The one-line value checks shared by the configuration (:mod:`dogwalk_env.config`) and the vehicle
models (:mod:`dogwalk_env.physics.vehicles`), which config itself imports: a leaf module, so both can."""

from __future__ import annotations

import dataclasses
import functools
import operator
from typing import Any, TypeVar

import numpy as np

__all__ = ["check_choice", "check_flag", "check_index", "named_fields", "real_array"]

_C = TypeVar("_C")


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    """ValueError naming ``name`` and the allowed ``choices`` unless ``value`` is one of them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")


def check_flag(name: str, value: object) -> None:
    """ValueError naming ``name`` unless ``value`` is a bool (``bool("no")`` is True: refuse, not guess)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")


def check_index(name: str, value: object, n: int) -> int:
    """``value`` as an index in 0..n-1 (an int, a numpy integer or a 0-d integer array; never a bool);
    ValueError naming ``name`` otherwise."""
    try:
        i = -1 if isinstance(value, (bool, np.bool_)) else operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        i = -1
    if not 0 <= i < n:
        raise ValueError(f"{name} must be an integer in 0..{n - 1}, got {value!r}")
    return i


def real_array(value: object) -> np.ndarray:
    """``value`` as a float64 array; ValueError unless its numbers are real (bool, int or float: a string
    such as "0.5", which numpy would parse, or a complex number, whose imaginary part it would drop, is
    refused rather than guessed at)."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as exc:  # a ragged list
        raise ValueError(str(exc)) from None
    if a.dtype.kind == "O":  # Python objects: numbers (Fraction, a float beside a numpy float) pass
        odd = next((v for v in a.flat if isinstance(v, (str, bytes, complex, np.complexfloating))), None)
        if odd is not None:
            raise ValueError(f"got {type(odd).__name__} {odd!r}, not a real number")
        try:
            return a.astype(np.float64)
        except (TypeError, ValueError, OverflowError) as exc:  # None; OverflowError: e.g. 10**400
            raise ValueError(str(exc)) from None
    if a.dtype.kind not in "biuf":
        what = {"U": "strings", "S": "bytes", "c": "complex numbers"}.get(a.dtype.kind, f"{a.dtype} values")
        raise ValueError(f"got {what}, not real numbers")
    return a.astype(np.float64, copy=False)


def named_fields(cls: type[_C]) -> type[_C]:
    """A keyword-only dataclass whose constructor names a misspelt field and lists the allowed ones
    (a TypeError, as the dataclass's own, but ``EnvConfig(presett=...)`` then says what ``preset`` is)."""
    init = cls.__init__
    allowed = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]

    @functools.wraps(init)
    def checked_init(self: Any, **kwargs: Any) -> None:
        unknown = [k for k in kwargs if k not in allowed]
        if unknown:
            raise TypeError(f"unknown {cls.__name__} field(s) {', '.join(map(repr, unknown))}; allowed: "
                            f"{', '.join(allowed)}")
        init(self, **kwargs)

    cls.__init__ = checked_init  # type: ignore[method-assign]
    return cls
