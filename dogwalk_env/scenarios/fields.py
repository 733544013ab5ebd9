"""Scenario errors and the field-level checks the schema classes share.

Every refusal is a :class:`ScenarioError` that names the field path (``obstacles[1].radius``), says what
is allowed, and names the source file when there is one. The helpers here turn one raw value (from YAML,
a dict or code) into a checked float, mapping or sequence, or refuse it with such an error.
"""

from __future__ import annotations

import math
import numbers
import reprlib
from collections.abc import Mapping, Sequence
from typing import Final

import numpy as np

from dogwalk_env.scenarios.limits import YAW_SLACK

__all__ = ["ScenarioError", "describe_value", "key_text", "short_repr"]


class ScenarioError(ValueError):
    """A scenario field is missing, malformed or describes an impossible start.

    Attributes:
        field: dotted/indexed path of the offending field, e.g. ``"obstacles[1].radius"``.
        detail: what is wrong and what is allowed.
        source: the file (or ``"<dict>"``) the scenario came from, or ``None`` for code.
    """

    def __init__(self, field: str, detail: str = "", source: str | None = None) -> None:
        # Keep every constructor argument in ``args`` so the error pickles (multiprocessing workers).
        super().__init__(field, detail, source)
        self.field = field
        self.detail = detail
        self.source = source

    def __str__(self) -> str:
        where = f"{self.source}: " if self.source else ""
        body = f"{self.field}: {self.detail}" if self.detail else self.field
        # One line whatever the parts hold (a YAML key or a file name may contain a line break).
        return " ".join((where + body).splitlines())

    def within(self, prefix: str) -> ScenarioError:
        """The same error with its field path nested under ``prefix`` (``"tank"`` -> ``"tank.length"``)."""
        if not prefix:
            return ScenarioError(self.field, self.detail, self.source)
        joined = prefix if not self.field else (
            f"{prefix}{self.field}" if self.field.startswith("[") else f"{prefix}.{self.field}"
        )
        return ScenarioError(joined, self.detail, self.source)

    def from_source(self, source: str | None) -> ScenarioError:
        """The same error, naming the file it came from."""
        return ScenarioError(self.field, self.detail, source)


# Bounded repr for messages: a value from YAML may be deeply nested, self-referencing or an alias bomb
# (nine levels of nine aliases are 9**9 leaves), so it is never printed or walked in full.
_SHORT_REPR: Final[reprlib.Repr] = reprlib.Repr()
_SHORT_REPR.maxlevel, _SHORT_REPR.maxlist, _SHORT_REPR.maxdict, _SHORT_REPR.maxtuple = 2, 4, 4, 4
_SHORT_REPR.maxstring, _SHORT_REPR.maxother, _SHORT_REPR.maxlong = 40, 40, 40


def _short(value: object) -> str:
    """Bounded ``repr`` of ``value`` for messages (at most 60 characters)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 160:
        # repr() of a huge int is slow, and refused beyond 4300 digits: count them instead.
        digits = int(value.bit_length() * math.log10(2))
        digits += abs(value) >= 10**digits
        return f"<{'-' if value < 0 else ''}{digits}-digit integer>"
    try:
        text = _SHORT_REPR.repr(value)
    except Exception:  # noqa: BLE001 -- a broken __repr__ must not hide the real error
        text = "<unprintable>"
    return text if len(text) <= 60 else text[:57] + "..."


def _describe(value: object) -> str:
    """Short ``type value`` text for error messages."""
    return f"{type(value).__name__} {_short(value)}"


def _key_text(key: object) -> str:
    """A mapping key as it appears in a field path: a short name as is, anything else shortened."""
    if isinstance(key, str) and len(key) <= 40 and key.isprintable():
        return key
    return _short(key)


def _real(value: object, name: str, unit: str = "") -> float:
    """``value`` as a finite float; bools, strings and other types are refused."""
    unit_txt = f" ({unit})" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                # PyYAML (YAML 1.1) reads "1e-3" as a string; "1.0e-3" is a float.
                hint = "; strings are not numbers (YAML reads 1e-3 as a string: write 1.0e-3)"
            except ValueError:
                pass
        raise ScenarioError(name, f"must be a number{unit_txt}, got {_describe(value)}{hint}")
    try:
        out = float(value)
    except (OverflowError, ValueError, TypeError):  # e.g. a 400-digit integer
        raise ScenarioError(name, f"must be a finite number{unit_txt}, got {_describe(value)}") from None
    if not math.isfinite(out):
        raise ScenarioError(name, f"must be a finite number{unit_txt}, got {out!r}")
    return out


def _bounded(value: object, name: str, unit: str, lo: float, hi: float, why: str, lo_open: bool = False) -> float:
    """``value`` as a finite float in [lo, hi] (or (lo, hi] with ``lo_open``); ``why`` says the reason."""
    out = _real(value, name, unit)
    if not ((lo < out) if lo_open else (lo <= out)) or not out <= hi:
        bracket = "(" if lo_open else "["
        raise ScenarioError(name, f"must be in {bracket}{lo!r}, {hi!r}] {unit} ({why}), got {out!r}")
    return out


def _angle(value: object, name: str) -> float:
    """A yaw (rad) in [-pi, pi]; within YAW_SLACK of +-pi it is stored as +-pi, further out refused."""
    out = _real(value, name, "rad")
    if abs(out) > math.pi + YAW_SLACK:
        raise ScenarioError(
            name, f"must be in [-pi, pi] rad (angles are not wrapped: write 4.71 as -1.571), got {out!r}"
        )
    if abs(abs(out) - math.pi) <= YAW_SLACK:  # a rounded pi (3.1415926, 3.14159265359) on either side
        return math.copysign(math.pi, out)
    return out


def _check_keys(data: object, where: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping:
    """Refuse a non-mapping, unknown keys or missing required keys; return the mapping."""
    if not isinstance(data, Mapping):
        raise ScenarioError(where or "<top level>", f"must be a mapping, got {_describe(data)}")
    allowed = (*required, *optional)
    prefix = f"{where}." if where else ""
    for key in data:
        if key not in allowed:
            raise ScenarioError(
                f"{prefix}{_key_text(key)}",
                f"unknown key {_short(key)}; allowed keys are {', '.join(allowed)}",
            )
    for key in required:
        if key not in data:
            raise ScenarioError(
                f"{prefix}{key}",
                f"missing required key {key!r} (required: {', '.join(required)}"
                + (f"; optional: {', '.join(optional)})" if optional else ")"),
            )
    return data


def _is_sequence(value: object) -> bool:
    """A list/tuple/array-like, but not a string, bytes or mapping."""
    if isinstance(value, np.ndarray):
        return value.ndim >= 1
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes, Mapping))


def _set(obj: object, name: str, value: object) -> None:
    """Store a normalised value on a frozen dataclass from ``__post_init__``."""
    object.__setattr__(obj, name, value)


# Public names of the bounded message helpers, for other loaders' messages (dogwalk.study.spec, dogwalk.replay).
short_repr = _short
describe_value = _describe
key_text = _key_text
